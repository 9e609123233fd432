// Private: byte order and float formats of the three C3D processor types.
#pragma once

#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <vector>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "kinrepair/io/c3d.h"

namespace kinrepair::c3d::detail {

inline std::uint16_t load_u16_le(const unsigned char* p) {
  return static_cast<std::uint16_t>(p[0] | (p[1] << 8));
}
inline std::uint16_t load_u16_be(const unsigned char* p) {
  return static_cast<std::uint16_t>((p[0] << 8) | p[1]);
}
inline std::uint32_t load_u32_le(const unsigned char* p) {
  return static_cast<std::uint32_t>(p[0]) | (static_cast<std::uint32_t>(p[1]) << 8) |
         (static_cast<std::uint32_t>(p[2]) << 16) | (static_cast<std::uint32_t>(p[3]) << 24);
}
inline std::uint32_t load_u32_be(const unsigned char* p) {
  return (static_cast<std::uint32_t>(p[0]) << 24) | (static_cast<std::uint32_t>(p[1]) << 16) |
         (static_cast<std::uint32_t>(p[2]) << 8) | static_cast<std::uint32_t>(p[3]);
}

// VAX F-float bits (after swapping the 16-bit halves into IEEE bit positions) to a float.
// Same layout as IEEE single but exponent bias 129 and no denormals/infinities: exponent 0
// means zero, otherwise value = IEEE value with the same bits / 4.
inline float vax_bits_to_float(std::uint32_t bits) {
  const std::uint32_t exponent = (bits >> 23) & 0xFF;
  if (exponent == 0) return 0.0f;  // zero (sign bit set would be a VAX "reserved operand")
  if (exponent > 2) return std::bit_cast<float>(bits - (2u << 23));  // exact: lower exponent by 2
  // Exponents 1 and 2 become IEEE denormals; ldexp rounds them correctly.
  const float mantissa = 1.0f + static_cast<float>(bits & 0x7FFFFF) / 8388608.0f;
  const float v = std::ldexp(mantissa, static_cast<int>(exponent) - 129);
  return (bits >> 31) ? -v : v;
}

// Reads 16-bit words and 32-bit floats in the byte order of one processor type.
struct Decoder {
  Processor processor = Processor::kIntel;

  std::uint16_t u16(const unsigned char* p) const {
    return processor == Processor::kSgi ? load_u16_be(p) : load_u16_le(p);
  }
  std::int16_t i16(const unsigned char* p) const { return static_cast<std::int16_t>(u16(p)); }
  float f32(const unsigned char* p) const {
    switch (processor) {
      case Processor::kIntel:
        return std::bit_cast<float>(load_u32_le(p));
      case Processor::kSgi:
        return std::bit_cast<float>(load_u32_be(p));
      case Processor::kDec: {
        // Two little-endian 16-bit words, the high-order word first.
        const std::uint32_t bits = (static_cast<std::uint32_t>(load_u16_le(p)) << 16) | load_u16_le(p + 2);
        return vax_bits_to_float(bits);
      }
    }
    return 0.0f;
  }
};

// Little-endian (Intel) writers.
inline void store_u16_le(unsigned char* p, std::uint16_t v) {
  p[0] = static_cast<unsigned char>(v & 0xFF);
  p[1] = static_cast<unsigned char>(v >> 8);
}
inline void store_f32_le(unsigned char* p, float v) {
  const std::uint32_t bits = std::bit_cast<std::uint32_t>(v);
  p[0] = static_cast<unsigned char>(bits & 0xFF);
  p[1] = static_cast<unsigned char>((bits >> 8) & 0xFF);
  p[2] = static_cast<unsigned char>((bits >> 16) & 0xFF);
  p[3] = static_cast<unsigned char>(bits >> 24);
}

// Host-order element storage of Parameter::data.
inline std::int16_t host_i16(const std::uint8_t* p) {
  std::int16_t v;
  std::memcpy(&v, p, 2);
  return v;
}
inline float host_f32(const std::uint8_t* p) {
  float v;
  std::memcpy(&v, p, 4);
  return v;
}

// Case-insensitive ASCII comparison (group and parameter names).
inline bool iequals(std::string_view a, std::string_view b) {
  if (a.size() != b.size()) return false;
  for (std::size_t i = 0; i < a.size(); ++i) {
    char x = a[i], y = b[i];
    if (x >= 'a' && x <= 'z') x = static_cast<char>(x - 32);
    if (y >= 'a' && y <= 'z') y = static_cast<char>(y - 32);
    if (x != y) return false;
  }
  return true;
}

// Reserves room for n elements of an empty vector and, for big buffers on Linux, asks for
// transparent huge pages before the first touch: a studio take fills hundreds of MB of fresh
// memory, and with 4 KiB pages the page faults cost several times the decoding itself.
template <class Container>
void reserve_large(Container& v, std::size_t n) {
  v.reserve(n);
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  const std::size_t bytes = n * sizeof(typename Container::value_type);
  constexpr std::uintptr_t kHuge = std::uintptr_t{2} << 20;
  if (bytes >= 4 * kHuge && v.data() != nullptr) {
    const auto begin = reinterpret_cast<std::uintptr_t>(v.data());
    const std::uintptr_t first = (begin + kHuge - 1) & ~(kHuge - 1);
    const std::uintptr_t last = (begin + bytes) & ~(kHuge - 1);
    if (last > first) ::madvise(reinterpret_cast<void*>(first), last - first, MADV_HUGEPAGE);  // a hint only
  }
#endif
}

// Word 4 of a point: negative = missing; else camera mask (high byte) and residual (low byte).
inline void decode_word4(std::int32_t w, float abs_scale, float* residual, std::uint8_t* cameras) {
  if (w < 0) {
    *residual = -1.0f;
    *cameras = 0;
  } else {
    *cameras = static_cast<std::uint8_t>((w >> 8) & 0xFF);
    *residual = static_cast<float>(w & 0xFF) * abs_scale;
  }
}

// Float word 4 converted to an integer first (rounded; NaN and negative = missing).
inline std::int32_t float_word4(float w) {
  if (!(w >= 0.0f)) return -1;
  if (w >= 2147483520.0f) return std::numeric_limits<std::int32_t>::max();
  return static_cast<std::int32_t>(w + 0.5f);
}

}  // namespace kinrepair::c3d::detail
