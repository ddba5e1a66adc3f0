// System calls and memory accounting for the bare-metal image. newlib-nano
// needs _sbrk for its heap; everything else it could pull in (stdio,
// signals, files) is left out by not calling it, and the few entry points
// that the C++ runtime reaches are answered here without the exception
// machinery.
#include "runtime.hpp"

#include "semihosting.hpp"

#include <malloc.h>  // memalign (newlib)

#include <cerrno>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <new>

extern "C" {
// Linker script symbols (ld/sections.ld): only their addresses mean anything.
extern char __text_start[], __text_end[], __rodata_start[], __rodata_end[];
extern char __data_start[], __data_end[], __bss_start[], __bss_end[];
extern char __heap_start[], __heap_end[], __stack_limit[], __stack_top[];
}

namespace mcu {
namespace {

std::uint32_t allocation_calls = 0;
char* heap_break = __heap_start;
char* heap_high_water = __heap_start;

std::uint32_t span(const char* begin, const char* end) {
  return static_cast<std::uint32_t>(end - begin);
}

}  // namespace

constexpr std::uint32_t stack_paint = 0x5A5AA5A5u;

MemoryUse memoryUse() {
  MemoryUse m;
  m.text = span(__text_start, __text_end);
  m.rodata = span(__rodata_start, __rodata_end);
  m.data = span(__data_start, __data_end);
  m.bss = span(__bss_start, __bss_end);
  m.heap = span(__heap_start, heap_high_water);
  const auto* word = reinterpret_cast<const std::uint32_t*>(__stack_limit);
  const auto* top = reinterpret_cast<const std::uint32_t*>(__stack_top);
  while (word < top && *word == stack_paint) ++word;
  m.stack = span(reinterpret_cast<const char*>(word), __stack_top);
  m.stack_capacity = span(__stack_limit, __stack_top);
  return m;
}

// Nothing below the stack pointer is live; a few words are left for this
// function's own use, in case it keeps any below its frame.
__attribute__((noinline)) void paintFreeStack() {
  std::uint32_t* sp;
  asm volatile("mov %0, sp" : "=r"(sp));
  for (auto* p = reinterpret_cast<std::uint32_t*>(__stack_limit); p < sp - 8; ++p) *p = stack_paint;
}

bool stackLimitReached() {
  return *reinterpret_cast<const std::uint32_t*>(__stack_limit) != stack_paint;
}

std::uint32_t allocationCount() { return allocation_calls; }

}  // namespace mcu

extern "C" {

// The heap runs from the end of .bss to the end of its region (ld/sections.ld).
void* _sbrk(std::ptrdiff_t increment) {
  char* const old_break = mcu::heap_break;
  if (increment > __heap_end - old_break || increment < __heap_start - old_break) {
    errno = ENOMEM;
    return reinterpret_cast<void*>(-1);
  }
  mcu::heap_break = old_break + increment;
  if (mcu::heap_break > mcu::heap_high_water) mcu::heap_high_water = mcu::heap_break;
  return old_break;
}

// -Wl,--wrap=NAME sends every call of NAME from other objects (libstdc++'s
// and our operator new, Eigen's aligned_malloc) here; __real_NAME is
// newlib's. newlib's own internal calls use the _r variants and are not
// counted, but nothing in this image calls into stdio.
void* __real_malloc(std::size_t size);
void* __real_calloc(std::size_t count, std::size_t size);
void* __real_realloc(void* pointer, std::size_t size);
void* __real_memalign(std::size_t alignment, std::size_t size);
void* __real_aligned_alloc(std::size_t alignment, std::size_t size);

void* __wrap_malloc(std::size_t size) {
  ++mcu::allocation_calls;
  return __real_malloc(size);
}
void* __wrap_calloc(std::size_t count, std::size_t size) {
  ++mcu::allocation_calls;
  return __real_calloc(count, size);
}
void* __wrap_realloc(void* pointer, std::size_t size) {
  ++mcu::allocation_calls;
  return __real_realloc(pointer, size);
}
void* __wrap_memalign(std::size_t alignment, std::size_t size) {
  ++mcu::allocation_calls;
  return __real_memalign(alignment, size);
}
void* __wrap_aligned_alloc(std::size_t alignment, std::size_t size) {
  ++mcu::allocation_calls;
  return __real_aligned_alloc(alignment, size);
}

// Reached by abort(), which newlib would route through raise() and _kill().
void abort() { mcu::fatal("abort"); }

// assert() with NDEBUG unset (e.g. a Debug build).
void __assert_func(const char* /*file*/, int /*line*/, const char* /*function*/,
                   const char* expression) {
  mcu::fatal(expression);
}

void _exit(int code) { mcu::exitProgram(code); }

}  // extern "C"

// The full libstdc++'s operator new throws std::bad_alloc, which links the
// unwinder and the exception objects even under -fno-exceptions;
// libstdc++_nano's (nano.specs) calls abort(). These replacements make the
// image the same with either and say why it stopped. Eigen's out-of-memory
// path (with exceptions off, operator new of SIZE_MAX) ends here too.
namespace {
void* allocateOrStop(std::size_t size) {
  if (size == 0) size = 1;
  void* p = std::malloc(size);
  if (p == nullptr) mcu::fatal("out of memory");
  return p;
}
void* allocateAlignedOrStop(std::size_t size, std::align_val_t alignment) {
  if (size == 0) size = 1;
  void* p = memalign(static_cast<std::size_t>(alignment), size);
  if (p == nullptr) mcu::fatal("out of memory");
  return p;
}
}  // namespace

void* operator new(std::size_t size) { return allocateOrStop(size); }
void* operator new[](std::size_t size) { return allocateOrStop(size); }
void* operator new(std::size_t size, const std::nothrow_t&) noexcept { return std::malloc(size); }
void* operator new[](std::size_t size, const std::nothrow_t&) noexcept { return std::malloc(size); }
void* operator new(std::size_t size, std::align_val_t a) { return allocateAlignedOrStop(size, a); }
void* operator new[](std::size_t size, std::align_val_t a) {
  return allocateAlignedOrStop(size, a);
}
void operator delete(void* p) noexcept { std::free(p); }
void operator delete[](void* p) noexcept { std::free(p); }
void operator delete(void* p, std::size_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t) noexcept { std::free(p); }
void operator delete(void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::align_val_t) noexcept { std::free(p); }
void operator delete(void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
void operator delete[](void* p, std::size_t, std::align_val_t) noexcept { std::free(p); }
