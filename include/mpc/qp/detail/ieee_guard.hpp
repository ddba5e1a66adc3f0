// The library's NaN and infinity guards (every "no NaN leaves the library"
// promise) need IEEE semantics: under -ffast-math or -ffinite-math-only the
// compiler may fold `x != x` and std::isfinite(x) to constants, and every
// guard silently disappears. Refuse to compile instead.
#pragma once

#if defined(__FINITE_MATH_ONLY__) && __FINITE_MATH_ONLY__
#error "mpc needs IEEE NaN/Inf semantics: do not build it with -ffast-math or -ffinite-math-only"
#endif
