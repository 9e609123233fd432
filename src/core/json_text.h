// JSON text for the library's and the CLI's outputs (internal: not installed; the public headers
// carry no JSON library types). File text reaches JSON by the rule of core/text.h.
#pragma once

#include <string>
#include <string_view>

#include <nlohmann/json.hpp>

namespace kinrepair {

// A copy of `value` with printable_utf8 applied to every string and object key in it.
nlohmann::json printable_json(const nlohmann::json& value);

// printable_json(value).dump(indent): the only way file text should reach a JSON output (nlohmann's
// dump throws on invalid UTF-8).
std::string dump_json(const nlohmann::json& value, int indent = -1);

// The JSON document in `text`, read from `where` (a path, or a name such as "template cmu41"). Throws
// FileError naming `where`: "invalid JSON: ..." at the byte of a syntax error, or without a place for
// what nlohmann reports otherwise (a number too large for a double, "1e400").
nlohmann::json parse_json_text(std::string_view text, const std::string& where);

}  // namespace kinrepair
