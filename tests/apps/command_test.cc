// OneLine (apps/command.h): a message from a file's text stays one line of
// UTF-8 on stderr, whatever bytes the file held.
#include <string>

#include <gtest/gtest.h>

#include "apps/command.h"

namespace retrotrack {
namespace {

TEST(OneLineTest, ControlCharactersAreEscaped) {
  EXPECT_EQ(OneLine("plain text, 1.5 mm"), "plain text, 1.5 mm");
  EXPECT_EQ(OneLine("features.line\nbreak.xyz"), "features.line\\nbreak.xyz");
  EXPECT_EQ(OneLine("a\r\tb"), "a\\r\\tb");
  EXPECT_EQ(OneLine(std::string("a\0b", 3)), "a\\x00b");
  EXPECT_EQ(OneLine("\x1b[31mred"), "\\x1B[31mred");  // no terminal escapes
  EXPECT_EQ(OneLine("\x7f"), "\\x7F");
}

TEST(OneLineTest, Utf8IsKeptAndOtherBytesEscaped) {
  EXPECT_EQ(OneLine("caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80"),
            "caf\xC3\xA9 \xE2\x82\xAC \xF0\x9F\x98\x80");
  EXPECT_EQ(OneLine("\x89PNG"), "\\x89PNG");              // a stray continuation byte
  EXPECT_EQ(OneLine("ab\xC3"), "ab\\xC3");                // a sequence cut short
  EXPECT_EQ(OneLine("\xC3z"), "\\xC3z");                  // a lead without its tail
  EXPECT_EQ(OneLine("\xC0\xAF"), "\\xC0\\xAF");           // overlong '/'
  EXPECT_EQ(OneLine("\xE0\x80\xAF"), "\\xE0\\x80\\xAF");  // overlong, 3 bytes
  EXPECT_EQ(OneLine("\xF4\x90\x80\x80"), "\\xF4\\x90\\x80\\x80");  // > U+10FFFF
  EXPECT_EQ(OneLine("\xFF\xFE"), "\\xFF\\xFE");
}

}  // namespace
}  // namespace retrotrack
