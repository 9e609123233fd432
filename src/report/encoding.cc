#include "report/encoding.h"

#include <cmath>

#include "kinrepair/core/error.h"
#include "kinrepair/core/runs.h"

namespace kinrepair::report {
namespace {

constexpr std::int64_t kMaxQuanta = std::int64_t{1} << 40;

void put_varint(std::string& out, std::uint64_t v) {
  while (v >= 0x80) {
    out.push_back(static_cast<char>((v & 0x7f) | 0x80));
    v >>= 7;
  }
  out.push_back(static_cast<char>(v));
}

std::uint64_t get_varint(std::string_view bytes, std::size_t& offset) {
  std::uint64_t v = 0;
  for (int shift = 0; shift < 64; shift += 7) {
    if (offset >= bytes.size()) throw Error("report data: track ends inside a number");
    const auto b = static_cast<std::uint8_t>(bytes[offset++]);
    v |= static_cast<std::uint64_t>(b & 0x7f) << shift;
    if (!(b & 0x80)) return v;
  }
  throw Error("report data: number longer than 64 bits");
}

constexpr char kAlphabet[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";

}  // namespace

std::vector<int> run_lengths(const std::vector<std::uint8_t>& mask) {
  const auto equal =
      find_equal_runs(static_cast<int>(mask.size()), [&](int f) { return mask[static_cast<std::size_t>(f)] ? 1 : 0; });
  std::vector<int> runs;
  if (!equal.empty() && equal.front().second == 1) runs.push_back(0);  // the leading run of 0s is empty
  for (const auto& r : equal) runs.push_back(r.first.length());
  return runs;
}

std::vector<std::uint8_t> expand_runs(const std::vector<int>& runs) {
  std::vector<std::uint8_t> mask;
  std::uint8_t v = 0;
  for (const int r : runs) {
    if (r < 0) throw Error("report data: negative run length");
    mask.insert(mask.end(), static_cast<std::size_t>(r), v);
    v ^= 1;
  }
  return mask;
}

void append_track(std::string& out, const double* values, std::size_t count, std::size_t stride, double quantum) {
  std::int64_t q1 = 0, q2 = 0;  // the two previous quantised values
  for (std::size_t i = 0; i < count; ++i) {
    const double x = values[i * stride] / quantum;
    if (!std::isfinite(x) || std::abs(x) > static_cast<double>(kMaxQuanta))
      throw Error("report data: a coordinate is not finite or too large to encode (" +
                  std::to_string(values[i * stride]) + ")");
    const std::int64_t q = std::llround(x);
    const std::int64_t d = q - 2 * q1 + q2;
    put_varint(out, (static_cast<std::uint64_t>(d) << 1) ^ static_cast<std::uint64_t>(d >> 63));
    q2 = q1;
    q1 = q;
  }
}

std::vector<double> read_track(std::string_view bytes, std::size_t& offset, std::size_t count, double quantum) {
  std::vector<double> values(count);
  std::int64_t q1 = 0, q2 = 0;
  for (std::size_t i = 0; i < count; ++i) {
    const std::uint64_t z = get_varint(bytes, offset);
    const auto d = static_cast<std::int64_t>((z >> 1) ^ (~(z & 1) + 1));
    const std::int64_t q = d + 2 * q1 - q2;
    values[i] = static_cast<double>(q) * quantum;
    q2 = q1;
    q1 = q;
  }
  return values;
}

std::string base64_encode(std::string_view bytes) {
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16 | static_cast<std::uint8_t>(bytes[i + 1]) << 8 |
                            static_cast<std::uint8_t>(bytes[i + 2]);
    out.push_back(kAlphabet[v >> 18]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(kAlphabet[(v >> 6) & 63]);
    out.push_back(kAlphabet[v & 63]);
  }
  if (i < bytes.size()) {
    std::uint32_t v = static_cast<std::uint8_t>(bytes[i]) << 16;
    if (i + 1 < bytes.size()) v |= static_cast<std::uint8_t>(bytes[i + 1]) << 8;
    out.push_back(kAlphabet[v >> 18]);
    out.push_back(kAlphabet[(v >> 12) & 63]);
    out.push_back(i + 1 < bytes.size() ? kAlphabet[(v >> 6) & 63] : '=');
    out.push_back('=');
  }
  return out;
}

std::string base64_decode(std::string_view text) {
  if (text.size() % 4 != 0) throw Error("base64: length is not a multiple of 4");
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    if (c == '+') return 62;
    if (c == '/') return 63;
    throw Error(std::string("base64: bad character '") + c + "'");
  };
  std::string out;
  out.reserve(text.size() / 4 * 3);
  for (std::size_t i = 0; i < text.size(); i += 4) {
    const bool pad2 = text[i + 2] == '=', pad3 = text[i + 3] == '=';
    if ((pad2 && !pad3) || ((pad2 || pad3) && i + 4 != text.size())) throw Error("base64: misplaced padding");
    const std::uint32_t v = value(text[i]) << 18 | value(text[i + 1]) << 12 | (pad2 ? 0 : value(text[i + 2]) << 6) |
                            (pad3 ? 0 : value(text[i + 3]));
    out.push_back(static_cast<char>(v >> 16));
    if (!pad2) out.push_back(static_cast<char>((v >> 8) & 0xff));
    if (!pad3) out.push_back(static_cast<char>(v & 0xff));
  }
  return out;
}

}  // namespace kinrepair::report
