#include "segmentation/textgrid_io.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "segmentation/text_decoding.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;
using namespace std::string_literals;

const fs::path kDataDir = SegmentationDataDir();

std::string ParseError(std::string_view bytes, const std::string& name = "f.TextGrid") {
  try {
    ParseTextGrid(bytes, name);
  } catch (const Error& e) {
    return e.what();
  }
  ADD_FAILURE() << "expected facework::Error";
  return "";
}

// The document make_fixtures.praat builds (utf16: after the non-ASCII edits).
TierDocument FixtureDocument(bool utf16) {
  TierDocument doc(0, 2.3);
  doc.AddTier(IntervalTier::FromBoundaries("phones", {0, 0.1, 1.0 / 3, 1.1, 2.3}, {"", "a", "say \"hi\"", "b"}));
  doc.AddTier(IntervalTier::FromBoundaries("words", {0, 0.1 + 0.2, 2.3}, {"w1", utf16 ? "caf\u00e9 \u00fc" : ""}));
  doc.AddTier(PointTier("events", {{0.5, "p1"}, {1.7, utf16 ? "\U0001F600 smile" : ""}}));
  doc.AddTier(PointTier("empty", {}));
  return doc;
}

// A small document and its long text, with line numbers for the corpus below.
TierDocument BaseDocument() {
  TierDocument doc(0, 2);
  doc.AddTier(IntervalTier::FromBoundaries("phones", {0, 1.5, 2}, {"a", "b"}));
  doc.AddTier(PointTier("events", {{0.5, "p"}}));
  return doc;
}

const std::vector<std::string> kBaseLines = {
    /* 1 */ "File type = \"ooTextFile\"",
    /* 2 */ "Object class = \"TextGrid\"",
    /* 3 */ "",
    /* 4 */ "xmin = 0 ",
    /* 5 */ "xmax = 2 ",
    /* 6 */ "tiers? <exists> ",
    /* 7 */ "size = 2 ",
    /* 8 */ "item []: ",
    /* 9 */ "    item [1]:",
    /* 10 */ "        class = \"IntervalTier\" ",
    /* 11 */ "        name = \"phones\" ",
    /* 12 */ "        xmin = 0 ",
    /* 13 */ "        xmax = 2 ",
    /* 14 */ "        intervals: size = 2 ",
    /* 15 */ "        intervals [1]:",
    /* 16 */ "            xmin = 0 ",
    /* 17 */ "            xmax = 1.5 ",
    /* 18 */ "            text = \"a\" ",
    /* 19 */ "        intervals [2]:",
    /* 20 */ "            xmin = 1.5 ",
    /* 21 */ "            xmax = 2 ",
    /* 22 */ "            text = \"b\" ",
    /* 23 */ "    item [2]:",
    /* 24 */ "        class = \"TextTier\" ",
    /* 25 */ "        name = \"events\" ",
    /* 26 */ "        xmin = 0 ",
    /* 27 */ "        xmax = 2 ",
    /* 28 */ "        points: size = 1 ",
    /* 29 */ "        points [1]:",
    /* 30 */ "            number = 0.5 ",
    /* 31 */ "            mark = \"p\" ",
};

std::string JoinLines(const std::vector<std::string>& lines, const std::string& eol = "\n") {
  std::string text;
  for (const std::string& line : lines) text += line + eol;
  return text;
}

// The base text with line `number` (1-based) replaced.
std::string WithLine(int number, const std::string& line) {
  std::vector<std::string> lines = kBaseLines;
  lines.at(static_cast<size_t>(number - 1)) = line;
  return JoinLines(lines);
}

// The first `count` lines of the base text.
std::string FirstLines(int count) {
  return JoinLines(std::vector<std::string>(kBaseLines.begin(), kBaseLines.begin() + count));
}

std::string ToUtf16(std::string_view utf8, bool big_endian) {
  // Enough for the ASCII and BMP text used here; surrogates come from Praat.
  std::string out = big_endian ? "\xFE\xFF" : "\xFF\xFE";
  for (size_t i = 0; i < utf8.size();) {
    const auto b = static_cast<unsigned char>(utf8[i]);
    uint32_t c = b;
    size_t length = 1;
    if (b >= 0xE0) {
      c = (b & 0x0F) << 12 | (static_cast<unsigned char>(utf8[i + 1]) & 0x3F) << 6 |
          (static_cast<unsigned char>(utf8[i + 2]) & 0x3F);
      length = 3;
    } else if (b >= 0xC0) {
      c = (b & 0x1F) << 6 | (static_cast<unsigned char>(utf8[i + 1]) & 0x3F);
      length = 2;
    }
    const char hi = static_cast<char>(c >> 8);
    const char lo = static_cast<char>(c & 0xFF);
    out += big_endian ? hi : lo;
    out += big_endian ? lo : hi;
    i += length;
  }
  return out;
}

// Swaps the bytes of UTF-16 text (BE <-> LE, the mark included).
std::string SwapUtf16(std::string bytes) {
  for (size_t i = 0; i + 1 < bytes.size(); i += 2) std::swap(bytes[i], bytes[i + 1]);
  return bytes;
}

// ----------------------------------------------------------- FormatPraatNumber

TEST(FormatPraatNumber, MatchesPraat) {
  // Values as Praat 6.3 wrote them into a short text file.
  const std::vector<std::pair<double, std::string>> cases = {
      {0, "0"},
      {-1.5, "-1.5"},
      {2.3, "2.3"},
      {1.0 / 3, "0.3333333333333333"},
      {2.0 / 3, "0.6666666666666666"},
      {0.1 + 0.2, "0.30000000000000004"},
      {1e-4, "0.0001"},
      {1e-5, "1e-05"},
      {1e-7, "1e-07"},
      {12345678.9, "12345678.9"},
      {1e15, "1e+15"},
      {1e16, "1e+16"},
      {123456789012345678.0, "1.2345678901234568e+17"},
      {1e21, "1e+21"},
      {5e-324, "4.94065645841247e-324"},
  };
  for (const auto& [value, expected] : cases) {
    EXPECT_EQ(FormatPraatNumber(value), expected) << "value " << value;
  }
  EXPECT_EQ(FormatPraatNumber(std::nan("")), "--undefined--");
  EXPECT_EQ(FormatPraatNumber(std::numeric_limits<double>::infinity()), "--undefined--");
}

TEST(FormatPraatNumber, RoundTrip) {
  std::mt19937_64 random(7);
  std::uniform_int_distribution<uint64_t> bits;
  int tested = 0;
  while (tested < 20000) {
    const uint64_t b = bits(random);
    double value;
    std::memcpy(&value, &b, sizeof(value));
    if (!std::isfinite(value)) continue;
    const std::string text = FormatPraatNumber(value);
    double back = 0;
    const auto result = std::from_chars(text.data(), text.data() + text.size(), back);
    ASSERT_EQ(result.ec, std::errc()) << text;  // what we write, we read
    ASSERT_EQ(back, value) << text;
    ++tested;
  }
}

// ------------------------------------------------------------ Praat fixtures

TEST(ReadTextGrid, PraatLong) {
  const fs::path path = kDataDir / "praat_long.TextGrid";
  EXPECT_EQ(ReadTextGrid(path), FixtureDocument(false));
  // We write what Praat writes, byte for byte.
  EXPECT_EQ(FormatTextGrid(FixtureDocument(false), TextGridFormat::kLong), ReadFile(path));
}

TEST(ReadTextGrid, PraatShort) {
  const fs::path path = kDataDir / "praat_short.TextGrid";
  EXPECT_EQ(ReadTextGrid(path), FixtureDocument(false));
  EXPECT_EQ(FormatTextGrid(FixtureDocument(false), TextGridFormat::kShort), ReadFile(path));
}

TEST(ReadTextGrid, PraatUtf16) {
  for (const char* name : {"praat_utf16_long.TextGrid", "praat_utf16_short.TextGrid"}) {
    SCOPED_TRACE(name);
    const fs::path path = kDataDir / name;
    const std::string bytes = ReadFile(path);
    ASSERT_EQ(bytes.substr(0, 2), "\xFE\xFF");  // Praat wrote UTF-16 BE with a mark
    EXPECT_EQ(ReadTextGrid(path), FixtureDocument(true));
    // The same file little-endian.
    EXPECT_EQ(ParseTextGrid(SwapUtf16(bytes), name), FixtureDocument(true));
    // We write the same text, as UTF-8.
    const TextGridFormat format =
        std::string(name).find("short") != std::string::npos ? TextGridFormat::kShort : TextGridFormat::kLong;
    EXPECT_EQ(FormatTextGrid(FixtureDocument(true), format), DecodeTextFile(bytes, name));
  }
}

TEST(ReadTextGrid, LineEndingsAndByteOrderMark) {
  const std::string text = ReadFile(kDataDir / "praat_long.TextGrid");
  std::string crlf;
  std::string cr;
  for (const char c : text) {
    crlf += c == '\n' ? "\r\n" : std::string(1, c);
    cr += c == '\n' ? '\r' : c;
  }
  const TierDocument expected = FixtureDocument(false);
  EXPECT_EQ(ParseTextGrid(crlf, "crlf"), expected);
  EXPECT_EQ(ParseTextGrid(cr, "cr"), expected);
  EXPECT_EQ(ParseTextGrid("\xEF\xBB\xBF" + text, "bom"), expected);
  EXPECT_EQ(ParseTextGrid(ToUtf16(crlf, false), "utf16le"), expected);
  EXPECT_EQ(ParseTextGrid(ToUtf16(cr, true), "utf16be"), expected);
}

TEST(ReadTextGrid, MissingFile) {
  const fs::path path = TestDir("textgrid") / "missing.TextGrid";
  try {
    ReadTextGrid(path);
    FAIL() << "expected facework::Error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
  }
}

// ---------------------------------------------------------------- round trips

TierDocument TrickyDocument() {
  TierDocument doc(-0.5, 3.0);
  doc.AddTier(
      IntervalTier::FromBoundaries("phones", {-0.5, 1e-5, 1.0 / 3, 0.1 + 0.2 + 0.1, 2.0 / 3, 1.0000000000000002, 3.0},
                                   {"", "say \"hi\"", "\"\"", "two\nlines", "caf\u00e9 \U0001F600", "tab\there"}));
  doc.AddTier(IntervalTier::FromBoundaries("q\"name", {-0.5, 3.0}, {"whole"}));
  doc.AddTier(PointTier("events", {{-0.5, "start"}, {1e-7, ""}, {2.9999999999999996, "!x"}}));
  doc.AddTier(PointTier("", {}));  // empty name, no points
  return doc;
}

TierDocument RandomDocument(std::mt19937_64* random) {
  std::uniform_real_distribution<double> time(-100.0, 100.0);
  std::vector<double> times;
  for (int i = 0; i < 40; ++i) times.push_back(time(*random));
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  TierDocument doc(times.front(), times.back());
  std::vector<std::string> labels;
  for (size_t i = 0; i + 1 < times.size(); ++i) labels.push_back("l" + std::to_string(i));
  doc.AddTier(IntervalTier::FromBoundaries("t", times, labels));
  std::vector<Point> points;
  for (size_t i = 0; i < times.size(); i += 3) points.push_back({times[i], "p"});
  doc.AddTier(PointTier("p", points));
  return doc;
}

TEST(TextGrid, RoundTrip) {
  const fs::path dir = TestDir("textgrid");
  for (const TextGridFormat format : {TextGridFormat::kLong, TextGridFormat::kShort}) {
    SCOPED_TRACE(format == TextGridFormat::kLong ? "long" : "short");
    const TierDocument doc = TrickyDocument();
    const fs::path path = dir / "tricky.TextGrid";
    WriteTextGrid(doc, path, format);
    EXPECT_EQ(ReadTextGrid(path), doc);
    std::mt19937_64 random(11);
    for (int i = 0; i < 20; ++i) {
      const TierDocument random_doc = RandomDocument(&random);
      EXPECT_EQ(ParseTextGrid(FormatTextGrid(random_doc, format), "random"), random_doc);
    }
  }
  // Only the target remains: the temporary file was renamed over it.
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

TEST(TextGrid, LongAndShortCarryTheSameValues) {
  const TierDocument doc = TrickyDocument();
  EXPECT_EQ(ParseTextGrid(FormatTextGrid(doc, TextGridFormat::kLong), "long"),
            ParseTextGrid(FormatTextGrid(doc, TextGridFormat::kShort), "short"));
  EXPECT_EQ(FormatTextGrid(BaseDocument(), TextGridFormat::kLong), JoinLines(kBaseLines));
}

TEST(TextGrid, PadsTiersToTheDocumentRange) {
  TierDocument doc(0, 3);
  doc.AddTier(IntervalTier::FromBoundaries("part", {0.5, 1, 2}, {"a", "b"}));
  doc.AddTier(IntervalTier("none", {}));
  doc.AddTier(PointTier("p", {{1.5, "x"}}));
  TierDocument padded(0, 3);
  padded.AddTier(IntervalTier::FromBoundaries("part", {0, 0.5, 1, 2, 3}, {"", "a", "b", ""}));
  padded.AddTier(IntervalTier::FromBoundaries("none", {0, 3}, {""}));
  padded.AddTier(PointTier("p", {{1.5, "x"}}));
  EXPECT_EQ(ParseTextGrid(FormatTextGrid(doc, TextGridFormat::kLong), "x"), padded);
  EXPECT_EQ(ParseTextGrid(FormatTextGrid(doc, TextGridFormat::kShort), "x"), padded);
}

TEST(TextGrid, NoTiers) {
  const TierDocument doc(0, 1);
  const std::string header = "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n";
  EXPECT_EQ(FormatTextGrid(doc, TextGridFormat::kLong),
            header + "xmin = 0 \nxmax = 1 \ntiers? <exists> \nsize = 0 \nitem []: (empty)\n");
  EXPECT_EQ(FormatTextGrid(doc, TextGridFormat::kShort), header + "0\n1\n<exists>\n0\n");
  EXPECT_EQ(ParseTextGrid(FormatTextGrid(doc, TextGridFormat::kLong), "x"), doc);
  EXPECT_EQ(ParseTextGrid(header + "0 1 <absent>\n", "x"), doc);
}

TEST(WriteTextGrid, InvalidInputLeavesFileIntact) {
  const fs::path dir = TestDir("textgrid");
  const fs::path path = dir / "keep.TextGrid";
  WriteTextGrid(BaseDocument(), path);
  const std::string before = ReadFile(path);
  TierDocument bad(0, 1);
  bad.AddTier(IntervalTier::FromBoundaries("t", {0, 1}, {"caf\xE9"}));  // Latin-1, not UTF-8
  try {
    WriteTextGrid(bad, path);
    FAIL() << "expected facework::Error";
  } catch (const Error& e) {
    EXPECT_EQ(std::string(e.what()),
              "tier \"t\": interval 1: expected valid UTF-8 text without NUL characters, got "
              "\"caf\xE9\"");
  }
  TierDocument nul(0, 1);
  nul.AddTier(PointTier("a\0b"s, {}));
  EXPECT_THROW(WriteTextGrid(nul, path), Error);
  EXPECT_EQ(ReadFile(path), before);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);
}

// ------------------------------------------------------------ lexical rules

TEST(ParseTextGrid, PraatLexicalRules) {
  // Free text between values is ignored, '!' starts a comment, strings may
  // span lines and contain "" and !, an old "ooTextFile short" header, '+'.
  const std::string text =
      "File type = \"ooTextFile short\" ! any first line with ooTextFile\n"
      "\"TextGrid\"  ! the class\n"
      "from +0 to 2 seconds, tiers? <exists> ! that <is> \"ignored\" 123\n"
      "count: 1\n"
      "IntervalTier \"IntervalTier\" named \"ph\"\"x\" spanning 0 2\n"
      "having 2 intervals:\n"
      "  [1] 0 1.5 \"multi\nline ! not a comment\"\n"
      "  [2] 1.5 2 \"\"\n";
  TierDocument expected(0, 2);
  expected.AddTier(IntervalTier::FromBoundaries("ph\"x", {0, 1.5, 2}, {"multi\nline ! not a comment", ""}));
  EXPECT_EQ(ParseTextGrid(text, "x"), expected);
}

TEST(ParseTextGrid, PartialTier) {
  // Other tools write tiers that cover part of the range; we keep them as they are.
  const std::string text =
      "File type = \"ooTextFile\"\nObject class = \"TextGrid\"\n\n0\n3\n<exists>\n1\n"
      "\"IntervalTier\"\n\"t\"\n0.5\n2\n1\n0.5\n2\n\"a\"\n";
  TierDocument expected(0, 3);
  expected.AddTier(IntervalTier::FromBoundaries("t", {0.5, 2}, {"a"}));
  EXPECT_EQ(ParseTextGrid(text, "x"), expected);
}

// ----------------------------------------------------------- malformed files

struct BadFile {
  std::string what;     // the defect
  std::string bytes;    // the file
  std::string message;  // the expected message, exactly
};

TEST(ParseTextGrid, MalformedCorpus) {
  const std::string f = "f.TextGrid:";
  const std::vector<BadFile> corpus = {
      {"empty file", "", f + "1: expected File type = \"ooTextFile\" on the first line, got end of file"},
      {"not a TextGrid", "hello\nworld\n",
       f + "1: expected File type = \"ooTextFile\" on the first line, got \"hello\""},
      {"binary TextGrid", "ooBinaryFile\x08TextGrid\x00\x00"s,
       f + "1: expected a TextGrid text file (File type = \"ooTextFile\"), got a binary Praat "
           "file (save it from Praat with \"Save as text file\")"},
      {"chronological TextGrid", "\"Praat chronological TextGrid text file\"\n0 1\n",
       f + "1: expected a TextGrid text file (File type = \"ooTextFile\"), got a chronological "
           "TextGrid, which is not supported (save it from Praat with \"Save as text file\")"},
      {"other class", WithLine(2, "Object class = \"Pitch 1\""),
       f + "2: expected Object class \"TextGrid\", got \"Pitch 1\""},
      {"truncated after the header", FirstLines(1),
       f + "1: expected a string (the object class \"TextGrid\"), got end of file"},
      {"truncated between values", FirstLines(20),
       f + "20: expected a number (the xmax of tier 1 \"phones\" interval 2), got end of file"},
      {"truncated without final newline", FirstLines(20).substr(0, FirstLines(20).size() - 1),
       f + "20: expected a number (the xmax of tier 1 \"phones\" interval 2), got end of file"},
      {"truncated inside a string", FirstLines(21) + "            text = \"b",
       f + "22: expected a closing '\"' for the string that starts on this line, got end of "
           "file"},
      {"too many tiers counted", WithLine(7, "size = 3 "),
       f + "31: expected a string (the class of tier 3), got end of file"},
      {"too few tiers counted", WithLine(7, "size = 1 "),
       f + "24: expected end of file after 1 tier, got \"TextTier\""},
      {"too many intervals counted", WithLine(14, "        intervals: size = 3 "),
       f + "24: expected a number (the xmin of tier 1 \"phones\" interval 3), got \"TextTier\""},
      {"huge interval count", WithLine(14, "        intervals: size = 1000000000000 "),
       f + "24: expected a number (the xmin of tier 1 \"phones\" interval 3), got \"TextTier\""},
      {"too few intervals counted", WithLine(14, "        intervals: size = 1 "),
       f + "17: expected the xmax of tier 1 \"phones\" interval 1, the tier's last, = the "
           "tier's xmax 2, got 1.5"},
      {"count out of range", WithLine(14, "        intervals: size = 99999999999999999999 "),
       f + "14: expected a whole number >= 0 (the number of intervals of tier 1 \"phones\"), "
           "got 99999999999999999999"},
      {"negative count", WithLine(7, "size = -1 "),
       f + "7: expected a whole number >= 0 (the number of tiers), got -1"},
      {"fractional count", WithLine(28, "        points: size = 1.5 "),
       f + "28: expected a whole number >= 0 (the number of points of tier 2 \"events\"), got "
           "1.5"},
      {"overlapping intervals", WithLine(20, "            xmin = 1.4 "),
       f + "20: expected the xmin of tier 1 \"phones\" interval 2 = the xmax of interval 1 "
           "(1.5), got 1.4 (overlapping intervals)"},
      {"non-adjacent intervals", WithLine(20, "            xmin = 1.6 "),
       f + "20: expected the xmin of tier 1 \"phones\" interval 2 = the xmax of interval 1 "
           "(1.5), got 1.6 (a gap between intervals)"},
      {"negative duration", WithLine(17, "            xmax = -1 "),
       f + "17: expected the xmax of tier 1 \"phones\" interval 1 > its xmin 0, got -1 (a "
           "negative duration)"},
      {"zero duration", WithLine(17, "            xmax = 0 "),
       f + "17: expected the xmax of tier 1 \"phones\" interval 1 > its xmin 0, got 0 (a zero "
           "duration)"},
      {"first interval after the tier start", WithLine(16, "            xmin = 0.1 "),
       f + "16: expected the xmin of tier 1 \"phones\" interval 1 = the tier's xmin 0, got 0.1"},
      {"huge number", WithLine(5, "xmax = 1e999 "), f + "5: expected a finite number (the TextGrid's xmax), got 1e999"},
      {"tiny number", WithLine(4, "xmin = -1e-400 "),
       f + "4: expected a finite number (the TextGrid's xmin), got -1e-400"},
      {"NaN", WithLine(17, "            xmax = nan "),
       f + "17: expected a finite number (the xmax of tier 1 \"phones\" interval 1), got nan"},
      {"-NaN", WithLine(17, "            xmax = -NaN "),
       f + "17: expected a finite number (the xmax of tier 1 \"phones\" interval 1), got -NaN"},
      {"infinity", WithLine(13, "        xmax = Infinity "),
       f + "13: expected a finite number (the xmax of tier 1 \"phones\"), got Infinity"},
      {"Praat's undefined", WithLine(30, "            number = --undefined-- "),
       f + "30: expected a finite number (the time of tier 2 \"events\" point 1), got "
           "--undefined--"},
      {"not a number", WithLine(16, "            xmin = 0x10 "),
       f + "16: expected a finite number (the xmin of tier 1 \"phones\" interval 1), got 0x10"},
      {"string for a number", WithLine(16, "            xmin = \"0\" "),
       f + "16: expected a number (the xmin of tier 1 \"phones\" interval 1), got \"0\""},
      {"number for a string", WithLine(18, "            text = 3 "),
       f + "18: expected a string (the text of tier 1 \"phones\" interval 1), got 3"},
      {"undoubled quote", WithLine(18, "            text = \"a\"b\" "),
       f + "18: expected white space after the closing '\"' of a string (a '\"' inside a "
           "string is written \"\"), got \"b\""},
      {"unknown tier class", WithLine(10, "        class = \"PitchTier\" "),
       f + "10: expected \"IntervalTier\" or \"TextTier\" (the class of tier 1), got "
           "\"PitchTier\""},
      {"duplicate tier name", WithLine(25, "        name = \"phones\" "),
       f + "25: expected a name for tier 2 not used by an earlier tier, got \"phones\""},
      {"point outside its tier", WithLine(30, "            number = 3 "),
       f + "30: expected the time of tier 2 \"events\" point 1 within the tier's [0, 2], got 3"},
      {"points not increasing",
       WithLine(28, "        points: size = 2 ") +
           "        points [2]:\n            number = 0.5\n            mark = \"q\"\n",
       f + "33: expected the time of tier 2 \"events\" point 2 > the time of point 1 (0.5), got "
           "0.5"},
      {"tier before the TextGrid", WithLine(12, "        xmin = -1 "),
       f + "12: expected the xmin of tier 1 \"phones\" >= the TextGrid's xmin 0, got -1"},
      {"tier after the TextGrid", WithLine(13, "        xmax = 3 "),
       f + "13: expected the xmax of tier 1 \"phones\" between its xmin 0 and the TextGrid's "
           "xmax 2, got 3"},
      {"TextGrid ends before it starts", WithLine(5, "xmax = -1 "),
       f + "5: expected the TextGrid's xmax >= its xmin 0, got -1"},
      {"unknown enum", WithLine(6, "tiers? <maybe> "), f + "6: expected <exists> or <absent> (tiers?), got <maybe>"},
      {"unclosed enum", WithLine(6, "tiers? <exists "),
       f + "6: expected a '>' closing the enumerated value, got \"<exists\""},
      {"enum for a number", WithLine(5, "xmax = <exists> "),
       f + "5: expected a number (the TextGrid's xmax), got <exists>"},
      {"Latin-1 label", WithLine(18, "            text = \"caf\xE9\" "),
       f + "18: expected valid UTF-8, got byte 0xe9 (is the file in another encoding? save it "
           "as UTF-8)"},
      {"NUL byte", WithLine(11, "        name = \"ph\0nes\" "s),
       f + "11: expected text, got a NUL character (UTF-16 without a byte-order mark?)"},
      {"odd UTF-16 length", ToUtf16(FirstLines(3), true) + "x",
       f + "4: expected an even number of bytes in UTF-16 text, got a stray last byte"},
      {"unpaired UTF-16 surrogate", ToUtf16(FirstLines(9), false) + "\x3D\xD8 \0"s,
       f + "10: expected a low surrogate after 0xd83d, got 0x0020"},
  };
  for (const BadFile& bad : corpus) {
    SCOPED_TRACE(bad.what);
    const std::string message = ParseError(bad.bytes);
    EXPECT_EQ(message, bad.message);
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line";
  }
}

TEST(ParseTextGrid, LineNumbersWithOtherLineEndingsAndEncodings) {
  const std::vector<std::string> lines = [] {
    std::vector<std::string> l = kBaseLines;
    l[19] = "            xmin = 1.4 ";  // line 20: overlap
    return l;
  }();
  const std::string prefix = "f.TextGrid:20: expected the xmin of tier 1";
  for (const std::string& text :
       {JoinLines(lines, "\r\n"), JoinLines(lines, "\r"), ToUtf16(JoinLines(lines, "\r\n"), true),
        ToUtf16(JoinLines(lines), false), "\xEF\xBB\xBF" + JoinLines(lines, "\r")}) {
    EXPECT_EQ(ParseError(text).substr(0, prefix.size()), prefix);
  }
}

TEST(ReadTextGrid, MalformedFileNamesThePath) {
  const fs::path path = TestDir("textgrid") / "bad.TextGrid";
  WriteFileAtomically(path, WithLine(20, "            xmin = 1.4 "));
  try {
    ReadTextGrid(path);
    FAIL() << "expected facework::Error";
  } catch (const Error& e) {
    const std::string prefix = path.string() + ":20: expected the xmin of tier 1";
    EXPECT_EQ(std::string(e.what()).substr(0, prefix.size()), prefix) << e.what();
  }
}

// Every prefix of a valid file, and random damage to it, gives either a
// document or a facework::Error naming the file and a line; never anything else.
TEST(ParseTextGrid, TruncationAndDamageNeverCrash) {
  const std::string text = JoinLines(kBaseLines);
  for (size_t n = 0; n < text.size(); ++n) {
    const std::string prefix = text.substr(0, n);
    // Dropping the final newline and the trailing space leaves a valid file.
    const bool complete = n + 2 >= text.size();
    try {
      ParseTextGrid(prefix, "f");
      EXPECT_TRUE(complete) << "prefix of " << n << " bytes parsed";
    } catch (const Error& e) {
      EXPECT_EQ(std::string(e.what()).substr(0, 2), "f:") << e.what();
    }
  }
  std::mt19937 random(3);
  const std::string utf16 = ReadFile(kDataDir / "praat_utf16_short.TextGrid");
  for (const std::string& original : {text, utf16}) {
    for (int trial = 0; trial < 3000; ++trial) {
      std::string damaged = original;
      const int edits = 1 + static_cast<int>(random() % 4);
      for (int e = 0; e < edits; ++e) {
        const size_t pos = random() % damaged.size();
        switch (random() % 3) {
          case 0:
            damaged[pos] = static_cast<char>(random() % 256);
            break;
          case 1:
            damaged.erase(pos, 1 + random() % 8);
            break;
          default:
            damaged.insert(pos, 1, "0123456789\"<>!- \n\r.e+"[random() % 22]);
        }
        if (damaged.empty()) damaged = "x";
      }
      try {
        const TierDocument doc = ParseTextGrid(damaged, "f");
        EXPECT_NO_THROW(doc.Check());
      } catch (const Error& e) {
        EXPECT_EQ(std::string(e.what()).substr(0, 2), "f:") << e.what();
      }
    }
  }
}

}  // namespace
}  // namespace facework
