// Text from files is bytes until it is shown.
//
// Labels, parameter strings, descriptions and paths are kept as the file's bytes everywhere in the
// library and written back unchanged. Only where they are shown (JSON, the HTML report, the
// terminal) are they made valid UTF-8: well-formed UTF-8 stays as it is and every byte that is not
// part of a well-formed sequence (a Latin-1 "é" is the single byte 0xE9) becomes the four
// characters `\xNN` (NN its value in upper-case hex), so the byte can still be told and nothing is
// lost silently. A backslash already in the text is left as it is. (The library's and the CLI's JSON
// outputs apply the same rule through dump_json, src/core/json_text.h, an internal header.)
#pragma once

#include <string>
#include <string_view>

namespace kinrepair {

// Whether `bytes` is well-formed UTF-8 (no overlong forms, surrogates or code points above U+10FFFF).
bool is_utf8(std::string_view bytes);

// `bytes` with every byte outside a well-formed UTF-8 sequence written as `\xNN` (the rule above).
std::string printable_utf8(std::string_view bytes);

// For the terminal: printable_utf8, and control characters other than tab and newline as `\xNN`, so a
// label cannot move the cursor or clear the screen.
std::string printable_terminal(std::string_view bytes);

}  // namespace kinrepair
