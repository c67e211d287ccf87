// Round trips and nominal reading of the label formats added for issue 7:
// CSV, JSON, HTK levels, MLF, EAF, and the ReadTiers/WriteTiers dispatch.
#include <gtest/gtest.h>

#include <cstdlib>
#include <filesystem>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "segmentation/eaf_io.h"
#include "segmentation/htk_label_io.h"
#include "segmentation/located_json.h"
#include "segmentation/mlf_io.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_csv_io.h"
#include "segmentation/tier_io.h"
#include "segmentation/tier_json_io.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

// Times that are whole milliseconds (so every format holds them exactly),
// labels that need quoting somewhere, an unlabelled interval, a point tier.
TierDocument RichDoc() {
  TierDocument doc(0.0, 1.25);
  doc.AddTier(IntervalTier::FromBoundaries("phones", {0.0, 0.12, 0.3, 0.555, 0.9, 1.25},
                                           {"_", "b", "a \"quoted\", with comma", "", "é~"}));
  doc.AddTier(IntervalTier::FromBoundaries("words", {0.12, 0.555, 0.9}, {"ba", "12"}));
  doc.AddTier(PointTier("events", {{0.2, "click"}, {1.0, "line\nbreak"}}));
  return doc;
}

// RichDoc without the point tier (for HTK, MLF and EAF).
TierDocument IntervalDoc() {
  TierDocument doc(0.0, 1.25);
  const TierDocument rich = RichDoc();
  doc.AddTier(rich.interval_tier(0));
  doc.AddTier(rich.interval_tier(1));
  return doc;
}

TEST(LocatedJson, LinesAndValues) {
  const LocatedJson root =
      LocatedJson::Parse("{\n \"a\": [1, -2.5e1,\n \"x\\u00e9\\ud83d\\ude00\"],\n \"b\": null}", "f.json");
  EXPECT_EQ(root.line(), 1);
  const auto& a = root.Member("a").elements();
  ASSERT_EQ(a.size(), 3u);
  EXPECT_EQ(a[1].Number(), -25.0);
  EXPECT_EQ(a[2].String(), "x\xc3\xa9\xf0\x9f\x98\x80");
  EXPECT_EQ(a[2].line(), 3);
  EXPECT_EQ(root.Member("b").kind(), LocatedJson::Kind::kNull);
  EXPECT_EQ(ErrorMessage([&] { a[2].Number(); }), "f.json:3: expected a number, got \"x\xc3\xa9\xf0\x9f\x98\x80\"");
  EXPECT_EQ(ErrorMessage([] { LocatedJson::Parse("[1,\n2,]", "f.json"); }),
            "f.json:2: expected a JSON value (an object, array, string, number, true, false or null), got \"]\"");
  EXPECT_EQ(ErrorMessage([] { LocatedJson::Parse("{\"a\":1,\"a\":2}", "f.json"); }),
            "f.json:1: expected each member name once in an object, got \"a\" again");
  EXPECT_NE(ErrorMessage([] { LocatedJson::Parse(std::string(100, '['), "f.json"); }).find("at most 64 nested"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([] { LocatedJson::Parse("1e999", "f.json"); }).find("range of a double"), std::string::npos);
  EXPECT_NE(ErrorMessage([] { LocatedJson::Parse("01", "f.json"); }).find("a JSON number"), std::string::npos);
  EXPECT_NE(ErrorMessage([] { LocatedJson::Parse("\"\\ud800\"", "f.json"); }).find("low surrogate"), std::string::npos);
  EXPECT_EQ(JsonQuote("a\"b\\\n\x01"), "\"a\\\"b\\\\\\n\\u0001\"");
}

TEST(TiersJson, RoundTrip) {
  const TierDocument doc = RichDoc();
  const std::string text = FormatTiersJson(doc);
  EXPECT_EQ(ParseTiersJson(text, "t.json"), doc);
  // Times that are not short decimals survive exactly too.
  TierDocument odd(0.0, 1.0);
  odd.AddTier(IntervalTier::FromBoundaries("t", {0.0, 1.0 / 3.0, 1.0}, {"a", "b"}));
  EXPECT_EQ(ParseTiersJson(FormatTiersJson(odd), "t.json"), odd);
  EXPECT_EQ(ParseTiersJson(FormatTiersJson(TierDocument()), "t.json"), TierDocument());
}

TEST(TiersJson, InvalidInputNamesTheLine) {
  const std::string good = FormatTiersJson(RichDoc());
  // Line 6 holds the second phones interval; make it overlap the first.
  std::string overlap = good;
  overlap.replace(overlap.find("{\"start_s\": 0.12, \"end_s\": 0.3"), 30, "{\"start_s\": 0.1, \"end_s\": 0.3");
  EXPECT_EQ(ErrorMessage([&] { ParseTiersJson(overlap, "t.json"); }),
            "t.json:6: expected a start time = the end of the previous interval of tier \"phones\" (0.12), got 0.1 "
            "(overlapping intervals)");
  EXPECT_NE(ErrorMessage([] {
              ParseTiersJson(R"({"format": "facework-tiers", "format_version": 2})", "t.json");
            }).find("t.json:1: expected a whole number from 1 to 1, got 2"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([] {
              ParseTiersJson(
                  "{\"format\": \"facework-tiers\", \"format_version\": 1, \"start_s\": 0, \"end_s\": 1,\n"
                  "\"tiers\": [{\"name\": \"a\", \"kind\": \"interval\", \"intervals\": [], \"extra\": 1}]}",
                  "t.json");
            }).find("t.json:2: expected one of the members"),
            std::string::npos);
}

TEST(TiersCsv, RoundTrip) {
  const TierDocument doc = RichDoc();
  const std::string text = FormatTiersCsv(doc);
  EXPECT_EQ(text.substr(0, 60), "# facework tiers start_s=0 end_s=1.25\ntier,start_s,end_s,lab");
  EXPECT_NE(text.find("phones,0.3,0.555,\"a \"\"quoted\"\", with comma\"\n"), std::string::npos) << text;
  EXPECT_NE(text.find("events,0.2,,click\n"), std::string::npos);
  EXPECT_EQ(ParseTiersCsv(text, "t.csv"), doc);
}

TEST(TiersCsv, Nominal) {
  // No range line, CRLF, interleaved tiers, a blank line, a BOM.
  const TierDocument doc =
      ParseTiersCsv("\xEF\xBB\xBFtier,start_s,end_s,label\r\na,0.5,1,x\r\nb,0.25,,p\r\n\r\na,1,2,y\r\n", "t.csv");
  EXPECT_EQ(doc.start_s(), 0.25);
  EXPECT_EQ(doc.end_s(), 2.0);
  ASSERT_EQ(doc.num_tiers(), 2u);
  EXPECT_EQ(doc.FindIntervalTier("a")->Labels(), (std::vector<std::string>{"x", "y"}));
  EXPECT_EQ(doc.FindPointTier("b")->size(), 1u);
  // Empty tiers cannot be written; they are dropped.
  TierDocument with_empty(0, 1);
  with_empty.AddTier(IntervalTier("empty", {}));
  EXPECT_EQ(ParseTiersCsv(FormatTiersCsv(with_empty), "t.csv").num_tiers(), 0u);
}

TEST(HtkLevels, RoundTrip) {
  // words ends at 0.9 s, phones at 1.25 s: HTK cannot say where words ends.
  EXPECT_NE(ErrorMessage([] { FormatHtkTranscription(IntervalDoc()); }).find("expected it to end with level 1"),
            std::string::npos);
  TierDocument nested(0.0, 0.9);
  nested.AddTier(
      IntervalTier::FromBoundaries("phones", {0.0, 0.12, 0.3, 0.555, 0.9}, {"_", "b", "a \"quoted\", with comma", ""}));
  nested.AddTier(IntervalTier::FromBoundaries("words", {0.12, 0.555, 0.9}, {"ba", "12"}));
  const std::string text = FormatHtkTranscription(nested);
  // Level 2 labels appear on the lines where their segments start; "12"
  // would read as a score, so it is quoted.
  EXPECT_EQ(text,
            "0 1200000 _\n"
            "1200000 3000000 b ba\n"
            "3000000 5550000 \"a \\\"quoted\\\", with comma\"\n"
            "5550000 9000000 \"\" \"12\"\n");
  EXPECT_EQ(ParseHtkTranscription(text, {"phones", "words"}, "t.lab"), nested);
}

TEST(HtkLevels, ReadsScoresAndLevels) {
  const TierDocument doc = ParseHtkLabelLevels(
      "0000000 2200000 ay -12.5 ice\n2200000 3600000 s -3\n3600000 4300000 k cream\n4300000 5000000 r\n", {}, "f.lab");
  ASSERT_EQ(doc.num_tiers(), 2u);
  EXPECT_EQ(doc.TierName(0), "level1");
  EXPECT_EQ(doc.interval_tier(0).Labels(), (std::vector<std::string>{"ay", "s", "k", "r"}));
  EXPECT_EQ(doc.interval_tier(1).Boundaries(), (std::vector<double>{0.0, 0.36, 0.5}));
  EXPECT_EQ(doc.interval_tier(1).Labels(), (std::vector<std::string>{"ice", "cream"}));
  // Alternatives after "///" are not read.
  EXPECT_EQ(ParseHtkLabelLevels("0 10 a\n///\n0 10 b\n", {"x"}, "f.lab").interval_tier(0).Labels(),
            (std::vector<std::string>{"a"}));
  EXPECT_EQ(ErrorMessage([] { ParseHtkLabelLevels("0 10 a 1 2\n", {}, "f.lab"); }),
            "f.lab:1: expected a label after a score, got a second score \"2\"");
}

TEST(HtkLevels, RejectsLevelsThatDoNotNest) {
  TierDocument doc(0.0, 1.0);
  doc.AddTier(IntervalTier::FromBoundaries("phones", {0.0, 0.5, 1.0}, {"a", "b"}));
  doc.AddTier(IntervalTier::FromBoundaries("gestural", {0.0, 0.45, 1.0}, {"a", "b"}));
  doc.AddTier(PointTier("p", {}));
  EXPECT_NE(ErrorMessage([&] { FormatHtkTranscription(doc); }).find("cannot hold points"), std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              FormatHtkTranscription(doc, {"phones", "gestural"});
            }).find("HTK levels must nest"),
            std::string::npos);
  EXPECT_EQ(FormatHtkTranscription(doc, {"gestural"}), "0 4500000 a\n4500000 10000000 b\n");
}

TEST(Mlf, RoundTrip) {
  TierDocument nested(0.0, 0.9);
  nested.AddTier(IntervalTier::FromBoundaries("phones", {0.0, 0.12, 0.3, 0.9}, {"_", "b", "."}));
  nested.AddTier(IntervalTier::FromBoundaries("words", {0.0, 0.12, 0.9}, {"", "b."}));
  TierDocument second(1.0, 2.0);
  second.AddTier(IntervalTier::FromBoundaries("phones", {1.0, 2.0}, {"x"}));
  const std::vector<MlfEntry> entries = {{MlfPattern("utt01"), nested}, {"*/dir/utt \"2\".rec", second}};
  const std::string text = FormatMlf(entries, {});
  EXPECT_EQ(text.substr(0, 22), "#!MLF!#\n\"*/utt01.lab\"\n");
  std::vector<MlfEntry> back = ParseMlf(text, "t.mlf", {"phones", "words"});
  ASSERT_EQ(back.size(), 2u);
  EXPECT_EQ(back[0], entries[0]);
  EXPECT_EQ(back[1].pattern, entries[1].pattern);
  EXPECT_EQ(*back[1].tiers.FindIntervalTier("phones"), *second.FindIntervalTier("phones"));
  EXPECT_EQ(MlfUtteranceId(back[1].pattern), "utt \"2\"");
}

TEST(Mlf, Nominal) {
  const std::vector<MlfEntry> entries =
      ParseMlf("#!MLF!#\r\n\"*/a.lab\"\r\n0 100 x\r\n100 300 y\r\n.\r\n\r\n\"*/b.lab\"\r\n.\r\n", "t.mlf");
  ASSERT_EQ(entries.size(), 2u);
  EXPECT_EQ(entries[0].tiers.interval_tier(0).Boundaries(), (std::vector<double>{0.0, 1e-5, 3e-5}));
  EXPECT_TRUE(entries[1].tiers.interval_tier(0).empty());
  EXPECT_EQ(ErrorMessage([] { ParseMlf("#!MLF!#\n\"*/a.lab\"\n0 100 x\n", "t.mlf"); }),
            "t.mlf:4: expected a line \".\" ending the transcription of \"*/a.lab\" (from line 2), got end of file");
  EXPECT_NE(ErrorMessage([] { ParseMlf("#!MLF!#\n\"*\" -> \"/labs\"\n", "t.mlf"); }).find("t.mlf:2:"),
            std::string::npos);
  EXPECT_EQ(ErrorMessage([] { ParseMlf("#!MLF!#\n\"*/a.lab\"\n0 100 x\n50 60 y\n.\n", "t.mlf"); }),
            "t.mlf:4: expected a start time = the previous line's end time 100, got 50 (overlapping labels)");
}

TEST(Eaf, RoundTrip) {
  const TierDocument doc = IntervalDoc();
  EafWriteOptions options;
  options.media_url = "file:///data/utt01.wav";
  const std::string text = FormatEaf(doc, options);
  EXPECT_NE(text.find("<TIME_SLOT TIME_SLOT_ID=\"ts1\" TIME_VALUE=\"0\"/>"), std::string::npos);
  EXPECT_NE(text.find("MIME_TYPE=\"audio/x-wav\""), std::string::npos);
  EXPECT_NE(text.find("a &quot;quoted&quot;, with comma"), std::string::npos);
  EXPECT_EQ(ParseEaf(text, "t.eaf"), doc);
  // Without empty labels the interior gap comes back as "" all the same.
  options.skip_empty_labels = true;
  EXPECT_EQ(ParseEaf(FormatEaf(doc, options), "t.eaf"), doc);
}

// xmllint (libxml2) as an independent XML reader: our EAF is well-formed and
// says it is UTF-8. Skipped when xmllint is not installed.
TEST(Eaf, XmllintReadsOurFiles) {
  if (std::system("command -v xmllint >/dev/null 2>&1") != 0) GTEST_SKIP() << "xmllint not installed (libxml2-utils)";
  const fs::path dir = TestDir("formats");
  EafWriteOptions options;
  options.author = "a & b <c>";
  WriteEaf(IntervalDoc(), dir / "t.eaf", options);
  EXPECT_EQ(std::system(("xmllint --noout " + (dir / "t.eaf").string()).c_str()), 0);
}

TEST(Eaf, WritingRejectsWhatEafCannotHold) {
  EXPECT_NE(ErrorMessage([] { FormatEaf(RichDoc()); }).find("ELAN has no point annotations"), std::string::npos);
  TierDocument short_interval(0, 1);
  short_interval.AddTier(IntervalTier::FromBoundaries("t", {0.0, 0.0004, 1.0}, {"a", "b"}));
  EXPECT_NE(ErrorMessage([&] { FormatEaf(short_interval); }).find("at least 1 ms"), std::string::npos);
  TierDocument negative(-1, 1);
  negative.AddTier(IntervalTier::FromBoundaries("t", {-1.0, 1.0}, {"a"}));
  EXPECT_NE(ErrorMessage([&] { FormatEaf(negative); }).find("expected a time from 0"), std::string::npos);
  TierDocument control(0, 1);
  control.AddTier(IntervalTier::FromBoundaries("t", {0.0, 1.0}, {"a\x01"}));
  EXPECT_NE(ErrorMessage([&] { FormatEaf(control); }).find("control characters"), std::string::npos);
}

// What ELAN writes for a Time_Subdivision child tier: unaligned slots between
// aligned ones, and a symbolic subdivision with REF_ANNOTATIONs.
constexpr const char* kElanFile = R"(<?xml version="1.0" encoding="UTF-8"?>
<ANNOTATION_DOCUMENT AUTHOR="" DATE="2020-01-01T00:00:00+01:00" FORMAT="3.0" VERSION="3.0">
    <HEADER MEDIA_FILE="" TIME_UNITS="milliseconds"/>
    <TIME_ORDER>
        <TIME_SLOT TIME_SLOT_ID="ts1" TIME_VALUE="100"/>
        <TIME_SLOT TIME_SLOT_ID="ts2"/>
        <TIME_SLOT TIME_SLOT_ID="ts3"/>
        <TIME_SLOT TIME_SLOT_ID="ts4" TIME_VALUE="400"/>
        <TIME_SLOT TIME_SLOT_ID="ts5" TIME_VALUE="600"/>
    </TIME_ORDER>
    <TIER LINGUISTIC_TYPE_REF="utt" TIER_ID="words">
        <ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a1" TIME_SLOT_REF1="ts1" TIME_SLOT_REF2="ts4">
            <ANNOTATION_VALUE>bonjour</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>
        <ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a2" TIME_SLOT_REF1="ts4" TIME_SLOT_REF2="ts5">
            <ANNOTATION_VALUE>&amp;co</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>
    </TIER>
    <TIER LINGUISTIC_TYPE_REF="sub" PARENT_REF="words" TIER_ID="syllables">
        <ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a3" TIME_SLOT_REF1="ts1" TIME_SLOT_REF2="ts2">
            <ANNOTATION_VALUE>bon</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>
        <ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a4" TIME_SLOT_REF1="ts2" TIME_SLOT_REF2="ts3">
            <ANNOTATION_VALUE>jo</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>
        <ANNOTATION><ALIGNABLE_ANNOTATION ANNOTATION_ID="a5" TIME_SLOT_REF1="ts3" TIME_SLOT_REF2="ts4">
            <ANNOTATION_VALUE>ur</ANNOTATION_VALUE></ALIGNABLE_ANNOTATION></ANNOTATION>
    </TIER>
    <TIER LINGUISTIC_TYPE_REF="sym" PARENT_REF="words" TIER_ID="gloss">
        <ANNOTATION><REF_ANNOTATION ANNOTATION_ID="a7" ANNOTATION_REF="a1" PREVIOUS_ANNOTATION="a6">
            <ANNOTATION_VALUE>day</ANNOTATION_VALUE></REF_ANNOTATION></ANNOTATION>
        <ANNOTATION><REF_ANNOTATION ANNOTATION_ID="a6" ANNOTATION_REF="a1">
            <ANNOTATION_VALUE>good</ANNOTATION_VALUE></REF_ANNOTATION></ANNOTATION>
        <ANNOTATION><REF_ANNOTATION ANNOTATION_ID="a8" ANNOTATION_REF="a2">
            <ANNOTATION_VALUE>etc</ANNOTATION_VALUE></REF_ANNOTATION></ANNOTATION>
    </TIER>
    <TIER LINGUISTIC_TYPE_REF="utt" TIER_ID="empty"/>
</ANNOTATION_DOCUMENT>
)";

TEST(Eaf, ReadsUnalignedSlotsAndReferences) {
  const TierDocument doc = ParseEaf(kElanFile, "elan.eaf");
  EXPECT_EQ(doc.start_s(), 0.0);
  EXPECT_EQ(doc.end_s(), 0.6);
  ASSERT_EQ(doc.num_tiers(), 4u);
  EXPECT_EQ(doc.FindIntervalTier("words")->Labels(), (std::vector<std::string>{"bonjour", "&co"}));
  // ts2, ts3 are evenly spaced between 100 and 400 ms.
  const std::vector<double> syllables = doc.FindIntervalTier("syllables")->Boundaries();
  ASSERT_EQ(syllables.size(), 4u);
  EXPECT_DOUBLE_EQ(syllables[1], 0.2);
  EXPECT_DOUBLE_EQ(syllables[2], 0.3);
  // The symbolic subdivision splits "bonjour" in PREVIOUS_ANNOTATION order.
  const IntervalTier& gloss = *doc.FindIntervalTier("gloss");
  EXPECT_EQ(gloss.Labels(), (std::vector<std::string>{"good", "day", "etc"}));
  EXPECT_DOUBLE_EQ(gloss[0].end_s, 0.25);
  EXPECT_TRUE(doc.FindIntervalTier("empty")->empty());
}

TEST(TierIo, AnyFormatToAnyOther) {
  const fs::path dir = TestDir("formats");
  const TierDocument doc = IntervalDoc();
  TierDocument nested(0.0, 1.25);
  nested.AddTier(doc.interval_tier(0));
  TierIoOptions options;
  options.htk_levels = {"phones"};
  const std::vector<std::string> names = {"a.TextGrid", "b.json", "c.csv", "d.eaf", "e.lab", "f.mlf"};
  for (const std::string& from : names) {
    WriteTiers(nested, dir / from, std::nullopt, options);
    const TierDocument read = ReadTiers(dir / from, std::nullopt, options);
    EXPECT_EQ(read, nested) << from;
    for (const std::string& to : names) {
      const fs::path out = dir / ("out_" + from + "_" + to);
      WriteTiers(read, out.string() + fs::path(to).extension().string(), std::nullopt, options);
      EXPECT_EQ(ReadTiers(out.string() + fs::path(to).extension().string(), std::nullopt, options), nested)
          << from << " -> " << to;
    }
  }
  // Short TextGrids by name.
  WriteTiers(doc, dir / "s.txt", TierFormat::kTextGridShort);
  EXPECT_EQ(ReadTiers(dir / "s.txt", ParseTierFormat("TextGrid-short")), ReadTextGrid(dir / "s.txt"));
  EXPECT_NE(ErrorMessage([&] { ReadTiers(dir / "s.txt"); }).find("expected a label file extension"), std::string::npos);
  EXPECT_THROW(ParseTierFormat("praat"), Error);
  EXPECT_EQ(ParseTierFormat("LAB"), TierFormat::kHtkLabel);
}

TEST(TierIo, MlfUtterances) {
  const fs::path dir = TestDir("formats");
  TierDocument a(0, 1);
  a.AddTier(IntervalTier::FromBoundaries("level1", {0.0, 1.0}, {"a"}));
  TierDocument b(0, 2);
  b.AddTier(IntervalTier::FromBoundaries("level1", {0.0, 2.0}, {"b"}));
  WriteMlf({{MlfPattern("u1"), a}, {MlfPattern("u2"), b}}, dir / "all.mlf");
  EXPECT_NE(ErrorMessage([&] { ReadTiers(dir / "all.mlf"); }).find("expected one transcription"), std::string::npos);
  TierIoOptions options;
  options.mlf_utterance = "u2";
  EXPECT_EQ(ReadTiers(dir / "all.mlf", std::nullopt, options), b);
  options.mlf_utterance = "*/u1.lab";
  EXPECT_EQ(ReadTiers(dir / "all.mlf", std::nullopt, options), a);
  options.mlf_utterance = "u3";
  EXPECT_THROW(ReadTiers(dir / "all.mlf", std::nullopt, options), Error);
}

TEST(TierIo, FailedWriteLeavesNoFile) {
  const fs::path dir = TestDir("formats");
  EXPECT_THROW(WriteTiers(RichDoc(), dir / "x.eaf"), Error);
  EXPECT_THROW(WriteTiers(RichDoc(), dir / "x.lab"), Error);
  EXPECT_FALSE(fs::exists(dir / "x.eaf"));
  EXPECT_FALSE(fs::exists(dir / "x.lab"));
  EXPECT_TRUE(fs::is_empty(dir));
}

}  // namespace
}  // namespace facework
