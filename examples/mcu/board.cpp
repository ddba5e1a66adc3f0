#include "board.hpp"

#if !defined(MCU_BOARD_NAME) || !defined(MCU_CORE_HZ)
#error "define MCU_BOARD_NAME and MCU_CORE_HZ (CMakeLists.txt does)"
#endif

namespace mcu {
const Board board = {MCU_BOARD_NAME, MCU_CORE_HZ};
}
