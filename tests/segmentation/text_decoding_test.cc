#include "segmentation/text_decoding.h"

#include <gtest/gtest.h>

#include <string>

#include "core/error.h"

namespace facework {
namespace {

using namespace std::string_literals;

std::string ErrorMessage(std::string_view bytes) {
  try {
    DecodeTextFile(bytes, "f.txt");
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected facework::Error for " << ::testing::PrintToString(bytes);
  return "";
}

// UTF-16 code units of text (ASCII and the characters used below), with a BOM.
std::string Utf16(const std::u16string& text, bool big_endian) {
  std::string out = big_endian ? "\xFE\xFF" : "\xFF\xFE";
  for (const char16_t unit : text) {
    const char hi = static_cast<char>(unit >> 8);
    const char lo = static_cast<char>(unit & 0xFF);
    out += big_endian ? hi : lo;
    out += big_endian ? lo : hi;
  }
  return out;
}

TEST(DecodeTextFile, Utf8) {
  EXPECT_EQ(DecodeTextFile("abc\n", "f"), "abc\n");
  EXPECT_EQ(DecodeTextFile("", "f"), "");
  EXPECT_EQ(DecodeTextFile("\xEF\xBB\xBF" "caf\xC3\xA9", "f"), "caf\xC3\xA9");  // BOM dropped
  EXPECT_EQ(DecodeTextFile("\xF0\x9F\x98\x80", "f"), "\xF0\x9F\x98\x80");    // U+1F600
}

TEST(DecodeTextFile, LineEndings) {
  EXPECT_EQ(DecodeTextFile("a\r\nb\r\n", "f"), "a\nb\n");
  EXPECT_EQ(DecodeTextFile("a\rb\r", "f"), "a\nb\n");
  EXPECT_EQ(DecodeTextFile("a\r\rb\n\r\n", "f"), "a\n\nb\n\n");
}

TEST(DecodeTextFile, Utf16) {
  const std::u16string text = u"caf\u00e9\r\n\U0001F600!";
  const std::string expected = "caf\xC3\xA9\n\xF0\x9F\x98\x80!";
  EXPECT_EQ(DecodeTextFile(Utf16(text, true), "f"), expected);
  EXPECT_EQ(DecodeTextFile(Utf16(text, false), "f"), expected);
}

TEST(DecodeTextFile, InvalidUtf8) {
  EXPECT_EQ(ErrorMessage("ok\nbad \xFF here"),
            "f.txt:2: expected valid UTF-8, got byte 0xff (is the file in another encoding? save "
            "it as UTF-8)");
  // Latin-1 e-acute, a truncated sequence, an overlong '/', a surrogate, > U+10FFFF.
  EXPECT_NE(ErrorMessage("caf\xE9").find("f.txt:1: expected valid UTF-8, got byte 0xe9"),
            std::string::npos);
  EXPECT_NE(ErrorMessage("\xE2\x82").find("f.txt:1: "), std::string::npos);
  EXPECT_NE(ErrorMessage("\xC0\xAF").find("f.txt:1: "), std::string::npos);
  EXPECT_NE(ErrorMessage("\xED\xA0\x80").find("f.txt:1: "), std::string::npos);
  EXPECT_NE(ErrorMessage("\n\r\n\r\xF4\x90\x80\x80").find("f.txt:4: "), std::string::npos);
  EXPECT_FALSE(IsValidUtf8("\xED\xA0\x80"));
  EXPECT_TRUE(IsValidUtf8("\xED\x9F\xBF"));  // U+D7FF, just below the surrogates
  EXPECT_TRUE(IsValidUtf8("\xF4\x8F\xBF\xBF"));  // U+10FFFF
}

TEST(DecodeTextFile, InvalidUtf16) {
  EXPECT_EQ(ErrorMessage(Utf16(u"ab\n", true) + "x"),
            "f.txt:2: expected an even number of bytes in UTF-16 text, got a stray last byte");
  EXPECT_EQ(ErrorMessage(Utf16(u"a\n\xDC00", false)),
            "f.txt:2: expected valid UTF-16, got a low surrogate 0xdc00 without a high one");
  EXPECT_EQ(ErrorMessage(Utf16(u"\xD83D" u"a", true)),
            "f.txt:1: expected a low surrogate after 0xd83d, got 0x0061");
  EXPECT_EQ(ErrorMessage(Utf16(u"\xD83D", true)),
            "f.txt:1: expected a low surrogate after 0xd83d, got end of file");
}

TEST(DecodeTextFile, Nul) {
  EXPECT_EQ(ErrorMessage("a\nb\0c"s),
            "f.txt:2: expected text, got a NUL character (UTF-16 without a byte-order mark?)");
  // UTF-16 without its byte-order mark.
  EXPECT_NE(ErrorMessage("\0F\0i\0l\0e"s).find("f.txt:1: expected text, got a NUL"),
            std::string::npos);
}

}  // namespace
}  // namespace facework
