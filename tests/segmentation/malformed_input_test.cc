// Every label parser on bad input: the corpus in
// tests/data/segmentation/malformed/ (see make_corpus.py there: truncated
// files, wrong counts, overlapping intervals, negative durations, bad
// encodings, huge numbers), then truncations and random mutations of valid
// files. Each failure must be a facework::Error "<file>:<line>: expected
// ..."; nothing may crash, hang or throw anything else.
#include <gtest/gtest.h>

#include <filesystem>
#include <functional>
#include <random>
#include <regex>
#include <sstream>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/eaf_io.h"
#include "segmentation/htk_label_io.h"
#include "segmentation/mlf_io.h"
#include "segmentation/phone_classes.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_csv_io.h"
#include "segmentation/tier_io.h"
#include "segmentation/tier_json_io.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

const fs::path kCorpus = SegmentationDataDir() / "malformed";

TEST(MalformedInput, Corpus) {
  std::istringstream manifest(ReadFile(kCorpus / "expected.tsv"));
  std::string row;
  int cases = 0;
  while (std::getline(manifest, row)) {
    if (row.empty() || row[0] == '#') continue;
    const std::vector<std::string> fields = Split(row, '\t');
    ASSERT_EQ(fields.size(), 3u) << row;
    const fs::path path = kCorpus / fields[0];
    std::string message;
    try {
      ReadTiers(path);
      ADD_FAILURE() << fields[0] << ": expected facework::Error, got a document";
      continue;
    } catch (const Error& e) {
      message = e.what();
    }
    const std::string prefix = StrCat(path.string(), ":", fields[1], ": expected ");
    EXPECT_EQ(message.rfind(prefix, 0), 0u) << fields[0] << ": " << message;
    EXPECT_NE(message.find(fields[2]), std::string::npos) << fields[0] << ": " << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << "one line: " << message;
    ++cases;
  }
  EXPECT_GE(cases, 50);
}

// Runs parse on text; it may succeed or throw facework::Error naming
// name:<line>: (and nothing else).
void ExpectCleanFailure(const std::function<void(const std::string&)>& parse, const std::string& text,
                        const std::string& name) {
  const std::regex kLocated("^" + name + ":[0-9]+: expected .*");
  try {
    parse(text);
  } catch (const Error& e) {
    EXPECT_TRUE(std::regex_match(e.what(), kLocated)) << e.what() << "\ninput: " << ::testing::PrintToString(text);
  }
}

struct Parser {
  std::string name;
  std::function<void(const std::string&)> parse;
  std::string valid;
};

std::vector<Parser> Parsers() {
  TierDocument doc(0.0, 1.0);
  doc.AddTier(IntervalTier::FromBoundaries("phones", {0.0, 0.25, 0.5, 1.0}, {"a", "\"b\"", ""}));
  doc.AddTier(IntervalTier::FromBoundaries("words", {0.0, 0.5, 1.0}, {"ab", "c"}));
  TierDocument with_points = doc;
  with_points.AddTier(PointTier("p", {{0.1, "x"}, {0.9, "y,z"}}));
  return {
      {"f.TextGrid", [](const std::string& t) { ParseTextGrid(t, "f.TextGrid"); },
       FormatTextGrid(with_points, TextGridFormat::kLong)},
      {"f.TextGrid", [](const std::string& t) { ParseTextGrid(t, "f.TextGrid"); },
       FormatTextGrid(with_points, TextGridFormat::kShort)},
      {"f.lab", [](const std::string& t) { ParseHtkLabelLevels(t, {}, "f.lab"); }, FormatHtkTranscription(doc)},
      {"f.lab", [](const std::string& t) { ParseHtkLabel(t, "x", "f.lab"); }, FormatHtkTranscription(doc)},
      {"f.mlf", [](const std::string& t) { ParseMlf(t, "f.mlf"); }, FormatMlf({{"*/a.lab", doc}, {"*/b.lab", doc}})},
      {"f.eaf", [](const std::string& t) { ParseEaf(t, "f.eaf"); }, FormatEaf(doc)},
      {"f.csv", [](const std::string& t) { ParseTiersCsv(t, "f.csv"); }, FormatTiersCsv(with_points)},
      {"f.json", [](const std::string& t) { ParseTiersJson(t, "f.json"); }, FormatTiersJson(with_points)},
      {"f.json", [](const std::string& t) { ParsePhoneClasses(t, "f.json"); },
       R"({"phones": [{"symbol": "a", "class": "vowel"}, {"symbol": "p", "class": "bilabial"}]})"},
  };
}

TEST(MalformedInput, EveryTruncationFailsCleanly) {
  for (const Parser& p : Parsers()) {
    ASSERT_NO_THROW(p.parse(p.valid)) << p.name;
    for (size_t n = 0; n < p.valid.size(); ++n) ExpectCleanFailure(p.parse, p.valid.substr(0, n), p.name);
  }
}

TEST(MalformedInput, RandomMutationsFailCleanly) {
  std::mt19937 rng(12345);
  const std::string specials = "\"\\<>&;,.-+e0123456789 \n\r\t/#!\xff\xfe\x00\xc3\xa9";
  for (const Parser& p : Parsers()) {
    for (int trial = 0; trial < 1500; ++trial) {
      std::string text = p.valid;
      const int edits = 1 + static_cast<int>(rng() % 4);
      for (int e = 0; e < edits && !text.empty(); ++e) {
        const size_t at = rng() % text.size();
        switch (rng() % 4) {
          case 0:
            text[at] = specials[rng() % specials.size()];
            break;
          case 1:
            text.erase(at, 1 + rng() % 8);
            break;
          case 2:
            text.insert(at, 1, specials[rng() % specials.size()]);
            break;
          default:
            text.insert(at, text.substr(rng() % text.size(), 1 + rng() % 20));  // duplicate a piece
        }
      }
      ExpectCleanFailure(p.parse, text, p.name);
    }
  }
}

}  // namespace
}  // namespace facework
