// The byte reader the fuzz cases decode from (qp_fuzz_case.hpp,
// planner_fuzz_case.hpp): any byte string is a valid case.
#pragma once

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>

namespace fuzzing {

/// Reads the case's bytes; past the end every read is zero.
class Bytes {
 public:
  Bytes(const std::uint8_t* data, std::size_t size) : data_(data), size_(size) {}
  unsigned byte() { return pos_ < size_ ? data_[pos_++] : 0u; }
  int below(int count) { return static_cast<int>(byte() % static_cast<unsigned>(count)); }
  /// A value in [−1, 1) with 16 bits of resolution.
  double unit() {
    const unsigned hi = byte();
    const unsigned lo = byte();
    return (static_cast<double>((hi << 8) | lo) - 32768.0) / 32768.0;
  }
  /// A number of any magnitude 10^[−max_exp, max_exp], or rarely 0, ±Inf, NaN.
  double number(int max_exp) {
    const unsigned kind = byte();
    if (kind == 0) return 0.0;
    if (kind == 1) return std::numeric_limits<double>::quiet_NaN();
    if (kind == 2) return std::numeric_limits<double>::infinity();
    if (kind == 3) return -std::numeric_limits<double>::infinity();
    const double mantissa = unit();
    if (kind < 128) return 4.0 * mantissa;  // ordinary scale, half the time
    const int e = static_cast<int>(byte() % static_cast<unsigned>(2 * max_exp + 1)) - max_exp;
    return mantissa * std::pow(10.0, e);
  }

 private:
  const std::uint8_t* data_;
  std::size_t size_;
  std::size_t pos_ = 0;
};

}  // namespace fuzzing
