#include "kinrepair/core/text.h"

#include <cstdint>

#include <fmt/format.h>

#include "core/json_text.h"
#include "kinrepair/core/error.h"

namespace kinrepair {
namespace {

// Length of the well-formed UTF-8 sequence starting at s[i], or 0 when the byte there starts none
// (Unicode 15, table 3-7).
std::size_t sequence_length(std::string_view s, std::size_t i) {
  const auto b = [&](std::size_t k) { return static_cast<std::uint8_t>(s[i + k]); };
  const std::size_t left = s.size() - i;
  const std::uint8_t c = b(0);
  if (c < 0x80) return 1;
  auto cont = [&](std::size_t k, std::uint8_t lo = 0x80, std::uint8_t hi = 0xBF) {
    return k < left && b(k) >= lo && b(k) <= hi;
  };
  if (c >= 0xC2 && c <= 0xDF) return cont(1) ? 2 : 0;
  if (c == 0xE0) return cont(1, 0xA0) && cont(2) ? 3 : 0;
  if ((c >= 0xE1 && c <= 0xEC) || c == 0xEE || c == 0xEF) return cont(1) && cont(2) ? 3 : 0;
  if (c == 0xED) return cont(1, 0x80, 0x9F) && cont(2) ? 3 : 0;  // no surrogates
  if (c == 0xF0) return cont(1, 0x90) && cont(2) && cont(3) ? 4 : 0;
  if (c >= 0xF1 && c <= 0xF3) return cont(1) && cont(2) && cont(3) ? 4 : 0;
  if (c == 0xF4) return cont(1, 0x80, 0x8F) && cont(2) && cont(3) ? 4 : 0;
  return 0;
}

void append_escape(std::string& out, std::uint8_t byte) {
  static const char* hex = "0123456789ABCDEF";
  out += "\\x";
  out += hex[byte >> 4];
  out += hex[byte & 15];
}

std::string escape(std::string_view s, bool controls) {
  std::string out;
  out.reserve(s.size());
  for (std::size_t i = 0; i < s.size();) {
    const std::size_t n = sequence_length(s, i);
    const auto c = static_cast<std::uint8_t>(s[i]);
    if (n == 0 || (controls && n == 1 && (c < 0x20 || c == 0x7F) && c != '\t' && c != '\n')) {
      append_escape(out, c);
      ++i;
    } else {
      out.append(s.substr(i, n));
      i += n;
    }
  }
  return out;
}

}  // namespace

bool is_utf8(std::string_view bytes) {
  for (std::size_t i = 0; i < bytes.size();) {
    const std::size_t n = sequence_length(bytes, i);
    if (n == 0) return false;
    i += n;
  }
  return true;
}

std::string printable_utf8(std::string_view bytes) {
  return is_utf8(bytes) ? std::string(bytes) : escape(bytes, false);
}

std::string printable_terminal(std::string_view bytes) { return escape(bytes, true); }

nlohmann::json printable_json(const nlohmann::json& value) {
  if (value.is_string()) {
    const auto& s = value.get_ref<const std::string&>();
    return is_utf8(s) ? value : nlohmann::json(escape(s, false));
  }
  if (value.is_array()) {
    nlohmann::json out = nlohmann::json::array();
    for (const auto& v : value) out.push_back(printable_json(v));
    return out;
  }
  if (value.is_object()) {
    nlohmann::json out = nlohmann::json::object();
    for (auto it = value.begin(); it != value.end(); ++it) out[printable_utf8(it.key())] = printable_json(it.value());
    return out;
  }
  return value;
}

std::string dump_json(const nlohmann::json& value, int indent) { return printable_json(value).dump(indent); }

nlohmann::json parse_json_text(std::string_view text, const std::string& where) {
  try {
    return nlohmann::json::parse(text);
  } catch (const nlohmann::json::parse_error& e) {
    throw FileError(where, FileLocation::byte(static_cast<std::int64_t>(e.byte)), fmt::format("invalid JSON: {}", e.what()));
  } catch (const nlohmann::json::exception& e) {  // out_of_range 406: a number too large for a double
    throw FileError(where, {}, fmt::format("invalid JSON: {}", e.what()));
  }
}

}  // namespace kinrepair
