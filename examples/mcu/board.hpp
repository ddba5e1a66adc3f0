// What the program needs to know about the board it was linked for; the
// values come from CMake (CMakeLists.txt, one image per board).
#pragma once

#include <cstdint>

namespace mcu {

struct Board {
  const char* name;       ///< TARGET in the report line
  std::uint32_t core_hz;  ///< SysTick's clock (the core clock) as the QEMU machine sets it
};

extern const Board board;

}  // namespace mcu
