#include "timer.hpp"

namespace mcu {
namespace {

volatile std::uint32_t& reg(std::uintptr_t address) {
  return *reinterpret_cast<volatile std::uint32_t*>(address);
}

constexpr std::uintptr_t syst_csr = 0xE000E010;  // control and status
constexpr std::uintptr_t syst_rvr = 0xE000E014;  // reload value
constexpr std::uintptr_t syst_cvr = 0xE000E018;  // current value (counts down)
constexpr std::uintptr_t scb_icsr = 0xE000ED04;  // interrupt control and state
constexpr std::uint32_t icsr_pendstset = 1u << 26;
constexpr std::uint32_t reload = 0x00FFFFFFu;
constexpr std::uint32_t period_bits = 24;

volatile std::uint32_t wraps = 0;

}  // namespace

void startTicks() {
  reg(syst_csr) = 0;
  reg(syst_rvr) = reload;
  reg(syst_cvr) = 0;  // any write clears the counter
  wraps = 0;
  reg(syst_csr) = 0x7;  // enable, interrupt on wrap, core clock
  // The counter holds 0 until its first reload, one tick later; a read
  // before that would look like a whole period gone.
  while (reg(syst_cvr) == 0) {
  }
}

std::uint64_t ticks() {
  // With interrupts masked, a wrap between the two reads leaves the SysTick
  // exception pending: a counter just reloaded (upper half) together with a
  // pending wrap means the wrap is not yet in `wraps`.
  asm volatile("cpsid i" ::: "memory");
  const std::uint32_t value = reg(syst_cvr);
  const bool pending = (reg(scb_icsr) & icsr_pendstset) != 0;
  std::uint32_t count = wraps;
  asm volatile("cpsie i" ::: "memory");
  if (pending && value > reload / 2) ++count;
  return (static_cast<std::uint64_t>(count) << period_bits) + (reload - value);
}

std::uint64_t ticksToNanoseconds(std::uint64_t t, std::uint32_t core_hz) {
  return (t * 1000000000ull + core_hz / 2) / core_hz;
}

void countdownLoop(std::uint32_t iterations) {
  asm volatile("1:\n\t"
               "subs %0, %0, #1\n\t"
               "bne 1b"
               : "+r"(iterations)
               :
               : "cc");
}

}  // namespace mcu

extern "C" void SysTick_Handler() { mcu::wraps = mcu::wraps + 1; }
