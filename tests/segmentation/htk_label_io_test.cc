#include "segmentation/htk_label_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;
using namespace std::string_literals;

std::string ParseError(std::string_view text) {
  try {
    ParseHtkLabel(text, "t", "f.lab");
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected facework::Error for " << ::testing::PrintToString(text);
  return "";
}

TEST(SecondsToHtkUnits, Rounding) {
  EXPECT_EQ(SecondsToHtkUnits(0.0), 0);
  EXPECT_EQ(SecondsToHtkUnits(0.1), 1000000);
  EXPECT_EQ(SecondsToHtkUnits(2.3), 23000000);
  EXPECT_EQ(SecondsToHtkUnits(1.23456789), 12345679);  // 12345678.9 -> up
  EXPECT_EQ(SecondsToHtkUnits(1.23456784), 12345678);  // 12345678.4 -> down
  EXPECT_EQ(SecondsToHtkUnits(1.5e-7), 2);             // halves away from zero
  EXPECT_EQ(SecondsToHtkUnits(2.5e-7), 3);
  EXPECT_EQ(SecondsToHtkUnits(-1.5e-7), -2);
  EXPECT_EQ(SecondsToHtkUnits(-2.5e-7), -3);
  EXPECT_EQ(SecondsToHtkUnits(0.49e-7), 0);
  EXPECT_EQ(SecondsToHtkUnits(9e11), 9000000000000000000);
}

TEST(SecondsToHtkUnits, InvalidInput) {
  EXPECT_THROW(SecondsToHtkUnits(std::nan("")), Error);
  EXPECT_THROW(SecondsToHtkUnits(std::numeric_limits<double>::infinity()), Error);
  EXPECT_THROW(SecondsToHtkUnits(1e12), Error);
  EXPECT_THROW(SecondsToHtkUnits(-1e12), Error);
}

TEST(HtkUnitsToSeconds, RoundTrip) {
  EXPECT_EQ(HtkUnitsToSeconds(1000000), 0.1);
  EXPECT_EQ(HtkUnitsToSeconds(23000000), 2.3);
  EXPECT_EQ(HtkUnitsToSeconds(-5), -5e-7);
  for (int64_t units = -100000; units <= 100000; units += 7) {
    ASSERT_EQ(SecondsToHtkUnits(HtkUnitsToSeconds(units)), units);
  }
  // Up to 2^50 units, as documented; random values and the edge itself.
  std::mt19937_64 random(1);
  std::uniform_int_distribution<int64_t> any(-(int64_t{1} << 50), int64_t{1} << 50);
  for (int i = 0; i < 200000; ++i) {
    const int64_t units = any(random);
    ASSERT_EQ(SecondsToHtkUnits(HtkUnitsToSeconds(units)), units);
  }
  for (int64_t units = (int64_t{1} << 50) - 1000; units <= (int64_t{1} << 50); ++units) {
    ASSERT_EQ(SecondsToHtkUnits(HtkUnitsToSeconds(units)), units);
    ASSERT_EQ(SecondsToHtkUnits(HtkUnitsToSeconds(-units)), -units);
  }
}

TEST(FormatHtkLabel, Nominal) {
  const IntervalTier tier = IntervalTier::FromBoundaries("phones", {0, 0.1, 0.25, 2.3}, {"sil", "a", "sil"});
  EXPECT_EQ(FormatHtkLabel(tier), "0 1000000 sil\n1000000 2500000 a\n2500000 23000000 sil\n");
  EXPECT_EQ(FormatHtkLabel(IntervalTier("empty", {})), "");
}

TEST(FormatHtkLabel, QuotesLabelsThatNeedIt) {
  const IntervalTier tier =
      IntervalTier::FromBoundaries("t", {0, 1, 2, 3, 4, 5, 6, 7, 8},
                                   {"", "two words", "back\\slash", "\"q", "'s", "tab\tnl\n", "caf\u00e9", "a\"b"});
  EXPECT_EQ(FormatHtkLabel(tier),
            "0 10000000 \"\"\n"
            "10000000 20000000 \"two words\"\n"
            "20000000 30000000 \"back\\\\slash\"\n"
            "30000000 40000000 \"\\\"q\"\n"
            "40000000 50000000 \"'s\"\n"
            "50000000 60000000 \"tab\\011nl\\012\"\n"
            "60000000 70000000 caf\u00e9\n"
            "70000000 80000000 a\"b\n");
  EXPECT_EQ(ParseHtkLabel(FormatHtkLabel(tier), "t", "x"), tier);
}

TEST(FormatHtkLabel, InvalidInput) {
  // 40 ns rounds to 0 units: start and end would coincide.
  const IntervalTier tier = IntervalTier::FromBoundaries("ph", {0, 0.1, 0.1 + 4e-8}, {"a", "b"});
  try {
    FormatHtkLabel(tier);
    FAIL() << "expected facework::Error";
  } catch (const Error& e) {
    const std::string prefix = "tier \"ph\": interval 2: expected a duration of at least one HTK unit (100 ns), got ";
    EXPECT_EQ(std::string(e.what()).substr(0, prefix.size()), prefix);
  }
  EXPECT_THROW(FormatHtkLabel(IntervalTier::FromBoundaries("ph", {0, 1e13}, {"a"})), Error);
}

TEST(HtkLabel, RoundTrip) {
  const fs::path dir = TestDir("htk");
  const IntervalTier tier = IntervalTier::FromBoundaries("phones", {0.05, 0.1234567, 0.5, 1.0, 2.9999999, 1000.0},
                                                         {"sil", "", "a b", "\\", "z"});
  const fs::path path = dir / "x.lab";
  WriteHtkLabel(tier, path);
  EXPECT_EQ(ReadHtkLabel(path, "phones"), tier);
  EXPECT_EQ(ReadHtkLabel(path, "other").name(), "other");
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(ParseHtkLabel, Nominal) {
  const std::string text =
      "\n"
      "0 1000000 sil -12.5\n"                   // a score
      "  1000000\t2500000   a  -3.0 WORD -4\n"  // tabs, spaces, auxiliary level
      "\n"
      "2500000 23000000 'quoted \\\"x\\\"'\n"  // single quotes, escapes
      "///\n"                                  // the next alternative is not read
      "0 23000000 other\n";
  const IntervalTier expected = IntervalTier::FromBoundaries("t", {0, 0.1, 0.25, 2.3}, {"sil", "a", "quoted \"x\""});
  EXPECT_EQ(ParseHtkLabel(text, "t", "x"), expected);
  EXPECT_TRUE(ParseHtkLabel("", "t", "x").empty());
  EXPECT_TRUE(ParseHtkLabel("\n \n", "t", "x").empty());
  EXPECT_EQ(ParseHtkLabel("0 5 \"\\101\\102\"\n", "t", "x")[0].label, "AB");  // octal escapes
  EXPECT_EQ(ParseHtkLabel("+0 5 a", "t", "x")[0].end_s, 5e-7);                // no final newline
}

TEST(ParseHtkLabel, LineEndingsAndEncodings) {
  const IntervalTier expected = IntervalTier::FromBoundaries("t", {0, 0.1, 0.25}, {"sil", "\u00e9"});
  EXPECT_EQ(ParseHtkLabel("0 1000000 sil\r\n1000000 2500000 \u00e9\r\n", "t", "x"), expected);
  EXPECT_EQ(ParseHtkLabel("0 1000000 sil\r1000000 2500000 \u00e9\r", "t", "x"), expected);
  EXPECT_EQ(ParseHtkLabel("\xEF\xBB\xBF"
                          "0 1000000 sil\n1000000 2500000 \u00e9\n",
                          "t", "x"),
            expected);
  std::string utf16le = "\xFF\xFE";
  for (const char c : "0 1000000 sil\n1000000 2500000 \xE9\n"s) {
    utf16le += c;
    utf16le += '\0';
  }
  EXPECT_EQ(ParseHtkLabel(utf16le, "t", "x"), expected);
  EXPECT_EQ(ParseError("0 1 a\r\n\r\n1 0 b\r\n").substr(0, 8), "f.lab:3:");
}

TEST(ParseHtkLabel, InvalidInput) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"0 1000000\n",
       "f.lab:1: expected \"<start> <end> <label>\" with times in 100 ns units, got "
       "\"0 1000000\""},
      {"sil\n",
       "f.lab:1: expected \"<start> <end> <label>\" with times in 100 ns units, got "
       "\"sil\""},
      {"0 1000000 a\n0.1 2000000 b\n", "f.lab:2: expected a start time in 100 ns units (a whole number), got \"0.1\""},
      {"0 1e6 a\n", "f.lab:1: expected an end time in 100 ns units (a whole number), got \"1e6\""},
      {"0 99999999999999999999 a\n",
       "f.lab:1: expected an end time in 100 ns units (a whole number), got "
       "\"99999999999999999999\""},
      {"0 10 a\n\n5 20 b\n",
       "f.lab:3: expected a start time = the previous line's end time 10, got 5 (overlapping "
       "labels)"},
      {"0 10 a\n15 20 b\n",
       "f.lab:2: expected a start time = the previous line's end time 10, got 15 (a gap between "
       "labels)"},
      {"0 10 a\n10 10 b\n",
       "f.lab:2: expected an end time > the start time 10, got 10 (a zero "
       "duration)"},
      {"10 5 a\n",
       "f.lab:1: expected an end time > the start time 10, got 5 (a negative "
       "duration)"},
      {"0 10 \"open\n", "f.lab:1: expected a closing \" for the label, got end of line"},
      {"#!MLF!#\n\"*/a.lab\"\n",
       "f.lab:1: expected an HTK label file, got a master label file (#!MLF!#), which is not "
       "supported"},
      {"0 10 a\n10 20 caf\xE9\n",
       "f.lab:2: expected valid UTF-8, got byte 0xe9 (is the file in another encoding? save it "
       "as UTF-8)"},
      {"0 10 \"\\351\"\n", "f.lab:1: expected a UTF-8 label without NUL characters, got \"\xE9\""},
      {"0 10 a\n10 20 b\0\n"s, "f.lab:2: expected text, got a NUL character (UTF-16 without a byte-order mark?)"},
  };
  for (const auto& [text, message] : cases) {
    EXPECT_EQ(ParseError(text), message) << ::testing::PrintToString(text);
  }
}

TEST(ReadHtkLabel, InvalidFileNamesThePath) {
  const fs::path path = TestDir("htk") / "bad.lab";
  WriteFileAtomically(path, "0 10 a\n5 20 b\n");
  try {
    ReadHtkLabel(path, "t");
    FAIL() << "expected facework::Error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()).substr(0, path.string().size() + 3), path.string() + ":2:");
  }
  EXPECT_THROW(ReadHtkLabel(path.parent_path() / "missing.lab", "t"), Error);
}

}  // namespace
}  // namespace facework
