// Output and exit through Arm semihosting: the debugger (here QEMU with
// -semihosting-config enable=on,target=native) services a `bkpt 0xAB`.
// Without a debugger attached a real board stops at the first call: this
// program is for emulation and debug probes, not for standalone flight code.
#pragma once

namespace mcu {

/// Writes a NUL-terminated string to the host console (SYS_WRITE0).
void writeString(const char* text);

/// Ends the program: QEMU exits with `code` (SYS_EXIT_EXTENDED).
[[noreturn]] void exitProgram(int code);

/// Writes "mcu-fatal: <what>" and exits with code 3.
[[noreturn]] void fatal(const char* what);

}  // namespace mcu
