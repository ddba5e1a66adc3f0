// A 64-bit tick counter from SysTick on the core clock (24 bits in hardware,
// extended by counting its wrap-around interrupts).
//
// Under QEMU with -icount shift=0, virtual time advances exactly 1 ns per
// emulated instruction, and SysTick counts that virtual time at the board's
// core clock: instructions = ticks × 10⁹ / core_hz. These are emulated
// instruction counts, not cycles: QEMU models no pipeline, wait states,
// caches or FPU latencies.
#pragma once

#include <cstdint>

namespace mcu {

/// Starts SysTick from zero on the core clock, with its wrap interrupt.
void startTicks();

/// Core-clock ticks since startTicks().
std::uint64_t ticks();

/// Nearest whole number of ns (emulated instructions under -icount shift=0).
std::uint64_t ticksToNanoseconds(std::uint64_t ticks, std::uint32_t core_hz);

/// Runs `iterations` × {subs, bne} plus a few instructions around them.
void countdownLoop(std::uint32_t iterations);

}  // namespace mcu
