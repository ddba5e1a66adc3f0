// A fixed-capacity text line with just the conversions the report needs, so
// that the image links no printf (newlib's pulls in stdio buffers and the heap).
#pragma once

#include <cstddef>
#include <cstdint>

namespace mcu {

class TextLine {
 public:
  TextLine& text(const char* s) {
    while (*s != '\0') put(*s++);
    return *this;
  }
  TextLine& number(std::uint64_t value) {
    char digits[20];
    int n = 0;
    do {
      digits[n++] = static_cast<char>('0' + value % 10);
      value /= 10;
    } while (value != 0);
    while (n > 0) put(digits[--n]);
    return *this;
  }
  TextLine& signedNumber(std::int64_t value) {
    if (value < 0) {
      put('-');
      return number(static_cast<std::uint64_t>(-(value + 1)) + 1);
    }
    return number(static_cast<std::uint64_t>(value));
  }
  /// d.dde±xx (`decimals` after the point), or "nan"/"inf". In float: the
  /// image then links no software double arithmetic at all, so a double
  /// that creeps into the planner's float path shows up in the symbol table.
  TextLine& scientific(float value, int decimals = 2) {
    if (value != value) return text("nan");
    if (value < 0.0f) {
      put('-');
      value = -value;
    }
    if (value > 3.4e38f) return text("inf");
    int exponent = 0;
    if (value != 0.0f) {
      while (value >= 10.0f) {
        value /= 10.0f;
        ++exponent;
      }
      while (value < 1.0f) {
        value *= 10.0f;
        --exponent;
      }
    }
    std::uint32_t scale = 1;
    for (int i = 0; i < decimals; ++i) scale *= 10;
    std::uint32_t mantissa = static_cast<std::uint32_t>(value * static_cast<float>(scale) + 0.5f);
    if (mantissa >= 10 * scale) {  // rounding carried into a new digit
      mantissa /= 10;
      ++exponent;
    }
    number(mantissa / scale);
    if (decimals > 0) {
      put('.');
      std::uint32_t rest = mantissa % scale;
      for (std::uint32_t d = scale / 10; d > 0; d /= 10) {
        put(static_cast<char>('0' + rest / d));
        rest %= d;
      }
    }
    put('e');
    put(exponent < 0 ? '-' : '+');
    const int magnitude = exponent < 0 ? -exponent : exponent;
    if (magnitude < 10) put('0');
    return number(static_cast<std::uint64_t>(magnitude));
  }
  const char* c_str() {
    buffer_[length_] = '\0';
    return buffer_;
  }

 private:
  void put(char c) {
    if (length_ + 1 < capacity) buffer_[length_++] = c;
  }
  static constexpr std::size_t capacity = 320;
  char buffer_[capacity] = {};
  std::size_t length_ = 0;
};

}  // namespace mcu
