// Text from files shown as valid UTF-8 (core/text.h): well-formed text unchanged, every other byte \xNN.
#include <gtest/gtest.h>

#include "core/json_text.h"
#include "kinrepair/core/text.h"

namespace kinrepair {
namespace {

TEST(Text, WellFormedUtf8IsKeptAndOtherBytesAreEscaped) {
  EXPECT_TRUE(is_utf8("LFHD"));
  EXPECT_TRUE(is_utf8("M\xC3\xBCller"));          // ü in UTF-8
  EXPECT_TRUE(is_utf8("\xF0\x9F\x98\x80"));       // U+1F600
  EXPECT_FALSE(is_utf8("M\xFCller"));             // ü in Latin-1
  EXPECT_FALSE(is_utf8("\xC0\xAF"));              // overlong "/"
  EXPECT_FALSE(is_utf8("\xED\xA0\x80"));          // a surrogate
  EXPECT_FALSE(is_utf8("\xF4\x90\x80\x80"));      // above U+10FFFF
  EXPECT_FALSE(is_utf8("ab\xE2\x82"));            // cut short
  EXPECT_EQ(printable_utf8("M\xC3\xBCller"), "M\xC3\xBCller");
  EXPECT_EQ(printable_utf8("M\xFCller"), "M\\xFCller");
  EXPECT_EQ(printable_utf8("\xC0\xAF"), "\\xC0\\xAF");
  EXPECT_EQ(printable_utf8("ab\xE2\x82"), "ab\\xE2\\x82");
  // A well-formed sequence after a stray byte is kept whole.
  EXPECT_EQ(printable_utf8("\xE9\xC3\xA9"), "\\xE9\xC3\xA9");
  EXPECT_TRUE(is_utf8(printable_utf8("\xFF\xFE\x80 x")));
}

TEST(Text, TheTerminalFormEscapesControlCharactersButKeepsLinesAndTabs) {
  EXPECT_EQ(printable_terminal("a\x1b[2Jb"), "a\\x1B[2Jb");
  EXPECT_EQ(printable_terminal("a\tb\nc"), "a\tb\nc");
  EXPECT_EQ(printable_terminal("R\xE9"), "R\\xE9");
}

TEST(Text, JsonDumpEscapesStringsAndKeysInsteadOfThrowing) {
  nlohmann::json j = {{"label", "R\xE9"}, {"list", {"ok", "\xFF"}}, {"n", 3}};
  j["k\xE9y"] = true;
  EXPECT_THROW((void)j.dump(), nlohmann::json::type_error);  // what nlohmann itself does
  const std::string text = dump_json(j);
  const nlohmann::json back = nlohmann::json::parse(text);
  EXPECT_EQ(back["label"], "R\\xE9");
  EXPECT_EQ(back["list"][1], "\\xFF");
  EXPECT_EQ(back["list"][0], "ok");
  EXPECT_EQ(back["n"], 3);
  EXPECT_TRUE(back.contains("k\\xE9y"));
}

}  // namespace
}  // namespace kinrepair
