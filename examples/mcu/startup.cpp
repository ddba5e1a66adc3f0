// Vector table and reset handler for a Cortex-M4F/M7 image (ld/sections.ld).
// Order in Reset_Handler: FPU on first (the compiler may use FPU registers
// in any code after it, copying included), then .data and .bss, the stack
// paint, the constructors, main.
#include "runtime.hpp"
#include "semihosting.hpp"

#include <cstdint>

extern "C" {
extern std::uint32_t __data_load_start[], __data_start[], __data_end[];
extern std::uint32_t __bss_start[], __bss_end[];
extern std::uint32_t __stack_top[];
using Constructor = void (*)();
extern Constructor __init_array_start[], __init_array_end[];

// C++ forbids calling main; this declares the same symbol under a name
// that may be called.
int applicationMain() asm("main");
[[noreturn]] void Reset_Handler();
void SysTick_Handler();  // timer.cpp
}

namespace {

volatile std::uint32_t& reg(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

constexpr std::uintptr_t scb_cpacr = 0xE000ED88;  // coprocessor access control
constexpr std::uintptr_t scb_cfsr = 0xE000ED28;   // configurable fault status
constexpr std::uintptr_t scb_hfsr = 0xE000ED2C;

[[noreturn]] void fault(const char* what) {
  // The status registers say which fault; print them in hex for the log.
  char text[] = "fault XXXX cfsr=00000000 hfsr=00000000";
  for (int i = 0; i < 4 && what[i] != '\0'; ++i) text[6 + i] = what[i];
  const auto hex = [&](int at, std::uint32_t value) {
    for (int i = 7; i >= 0; --i, value >>= 4) {
      text[at + i] = "0123456789abcdef"[value & 0xF];
    }
  };
  hex(16, reg(scb_cfsr));
  hex(30, reg(scb_hfsr));
  mcu::fatal(text);
}

void nmiHandler() { fault("nmi"); }
void hardFaultHandler() { fault("hard"); }
void memManageHandler() { fault("mem"); }
void busFaultHandler() { fault("bus"); }
void usageFaultHandler() { fault("use"); }
void unexpectedHandler() { fault("irq"); }

using Handler = void (*)();
struct VectorTable {
  std::uint32_t* initial_stack;
  Handler handlers[15];
};

}  // namespace

// Entries 1–15 of the Armv7-M table; no device interrupt is enabled, so the
// table stops before them.
// clang-format off
extern "C" __attribute__((section(".vectors"), used)) const VectorTable vector_table = {
    __stack_top,
    {
        Reset_Handler,
        nmiHandler,
        hardFaultHandler,
        memManageHandler,
        busFaultHandler,
        usageFaultHandler,
        nullptr, nullptr, nullptr, nullptr,  // reserved
        unexpectedHandler,                   // SVCall
        unexpectedHandler,                   // debug monitor
        nullptr,                             // reserved
        unexpectedHandler,                   // PendSV
        SysTick_Handler,
    }};
// clang-format on

extern "C" void Reset_Handler() {
  // CP10 and CP11 (the FPU) full access; the barriers make the next
  // instruction see it.
  reg(scb_cpacr) |= 0xFu << 20;
  asm volatile("dsb\n\tisb" ::: "memory");

  const std::uint32_t* from = __data_load_start;
  for (std::uint32_t* to = __data_start; to < __data_end;) *to++ = *from++;
  for (std::uint32_t* to = __bss_start; to < __bss_end;) *to++ = 0;

  // runtime.cpp finds the deepest overwritten word of the paint.
  mcu::paintFreeStack();

  for (Constructor* c = __init_array_start; c < __init_array_end; ++c) (*c)();

  mcu::exitProgram(applicationMain());
}
