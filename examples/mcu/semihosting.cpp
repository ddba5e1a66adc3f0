#include "semihosting.hpp"

#include <cstdint>

namespace mcu {
namespace {

constexpr std::uint32_t sys_write0 = 0x04;
constexpr std::uint32_t sys_exit_extended = 0x20;
constexpr std::uint32_t adp_stopped_application_exit = 0x20026;

// r0 = operation, r1 = argument; the host writes the result to r0. The
// memory clobber makes the compiler store what r1 points to before the trap.
std::uint32_t semihostingCall(std::uint32_t operation, const void* argument) {
  register std::uint32_t r0 asm("r0") = operation;
  register const void* r1 asm("r1") = argument;
  asm volatile("bkpt 0xAB" : "+r"(r0) : "r"(r1) : "memory");
  return r0;
}

}  // namespace

void writeString(const char* text) { semihostingCall(sys_write0, text); }

void exitProgram(int code) {
  // The extended call carries the exit code; the plain SYS_EXIT of 32-bit
  // semihosting can only say "success" or "failure".
  const std::uint32_t block[2] = {adp_stopped_application_exit, static_cast<std::uint32_t>(code)};
  for (;;) semihostingCall(sys_exit_extended, block);
}

void fatal(const char* what) {
  writeString("mcu-fatal: ");
  writeString(what);
  writeString("\n");
  exitProgram(3);
}

}  // namespace mcu
