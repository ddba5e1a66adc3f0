// What the image knows about its own memory: section sizes from the linker
// script's symbols, the heap's high-water mark from _sbrk, the stack's from
// the pattern startup.cpp paints over it, and a count of allocation calls.
#pragma once

#include <cstdint>

namespace mcu {

struct MemoryUse {
  std::uint32_t text = 0;    ///< vector table and code
  std::uint32_t rodata = 0;  ///< constants, unwind tables, constructor list
  std::uint32_t data = 0;    ///< initialised variables: in RAM, and their initial values in flash
  std::uint32_t bss = 0;     ///< zero-initialised variables
  std::uint32_t heap = 0;    ///< highest heap break so far minus the heap's start
  std::uint32_t stack = 0;   ///< deepest stack use so far (painted words overwritten)
  std::uint32_t stack_capacity = 0;
  std::uint32_t flash() const { return text + rodata + data; }
  std::uint32_t ram() const { return data + bss + heap; }
};

MemoryUse memoryUse();

/// Paints the stack below the caller's frame again, so that the next
/// memoryUse().stack is the deepest use from here on (startup.cpp paints it
/// first, before the constructors).
void paintFreeStack();

/// True when the stack's lowest painted word was overwritten: it may have
/// overflowed, and stack_bytes is then a lower bound.
bool stackLimitReached();

/// malloc, calloc, realloc, memalign and aligned_alloc calls so far (the
/// linker wraps them; C++ new goes through malloc, see runtime.cpp).
std::uint32_t allocationCount();

}  // namespace mcu
