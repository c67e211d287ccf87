// Checks our TextGrid files against Praat itself: Praat reads a file we wrote
// and prints its tiers and boundaries (tests/data/segmentation/print_tiers.praat);
// the printout must equal the one we compute from our own reading of the file.
// Skipped when Praat is not installed (Debian package "praat").

#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "core/strings.h"
#include "segmentation/textgrid_io.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

const fs::path kPraat = "/usr/bin/praat";
const fs::path kScript = SegmentationDataDir() / "print_tiers.praat";

// Runs Praat on print_tiers.praat for the file; returns stdout and stderr and
// sets *status to the exit status.
std::string RunPraat(const fs::path& textgrid, int* status) {
  const std::string command = StrCat(kPraat.string(), " --run '", kScript.string(), "' '", textgrid.string(), "' 2>&1");
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    *status = -1;
    return "popen failed";
  }
  std::string output;
  char buffer[4096];
  size_t n;
  while ((n = std::fread(buffer, 1, sizeof(buffer), pipe)) > 0) output.append(buffer, n);
  const int raw = ::pclose(pipe);
  *status = WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  return output;
}

// What print_tiers.praat prints for doc, computed by us.
std::string ExpectedPrintout(const TierDocument& doc) {
  const auto n = [](double x) { return FormatPraatNumber(x); };
  std::string out = StrCat("grid ", n(doc.start_s()), " ", n(doc.end_s()), " ", doc.num_tiers(), "\n");
  for (size_t i = 0; i < doc.num_tiers(); ++i) {
    if (doc.IsIntervalTier(i)) {
      const IntervalTier& tier = doc.interval_tier(i);
      out += StrCat("tier ", i + 1, " interval \"", tier.name(), "\" ", tier.size(), "\n");
      for (const Interval& interval : tier.intervals()) {
        out += StrCat(n(interval.start_s), " ", n(interval.end_s), " \"", interval.label, "\"\n");
      }
    } else {
      const PointTier& tier = doc.point_tier(i);
      out += StrCat("tier ", i + 1, " point \"", tier.name(), "\" ", tier.size(), "\n");
      for (const Point& point : tier.points()) {
        out += StrCat(n(point.time_s), " \"", point.label, "\"\n");
      }
    }
  }
  return out;
}

// Boundaries that stress number formatting, labels that stress quoting and
// encoding, a tier that needs padding.
TierDocument StressDocument() {
  std::mt19937_64 random(5);
  std::uniform_real_distribution<double> uniform(0.0, 3.0);
  std::vector<double> times = {0.0, 1e-5, 1.0 / 3, 0.1 + 0.2, 2.0 / 3, 1.0000000000000002, 3.0};
  for (int i = 0; i < 30; ++i) times.push_back(uniform(random));
  std::sort(times.begin(), times.end());
  times.erase(std::unique(times.begin(), times.end()), times.end());
  std::vector<std::string> labels;
  const std::vector<std::string> samples = {
      "",          "a",          "say \"hi\"",      "\"\"",     "caf\u00e9", "\U0001F600 smile",
      "tab\there", "two\nlines", "! not a comment", "<exists>", "12.5"};
  for (size_t i = 0; i + 1 < times.size(); ++i) labels.push_back(samples[i % samples.size()]);

  TierDocument doc(0.0, 3.0);
  doc.AddTier(IntervalTier::FromBoundaries("phones", times, labels));
  doc.AddTier(IntervalTier::FromBoundaries("q\"name", {0.0, 0.1 + 0.2 + 0.1, 3.0}, {"x", ""}));
  doc.AddTier(PointTier("events", {{1e-7, "p1"}, {1.5, ""}, {2.9999999999999996, "\u00fc"}}));
  doc.AddTier(PointTier("empty", {}));
  doc.AddTier(IntervalTier::FromBoundaries("partial", {0.5, 1.0, 2.0}, {"a", "b"}));
  return doc;
}

TEST(TextGridPraat, PraatReadsWhatWeWrite) {
  if (!fs::exists(kPraat)) {
    GTEST_SKIP() << kPraat << " is not installed (apt-get install praat); cannot compare with Praat";
  }
  ASSERT_TRUE(fs::exists(kScript)) << kScript;
  const fs::path dir = TestDir("praat");
  const TierDocument doc = StressDocument();
  for (const TextGridFormat format : {TextGridFormat::kLong, TextGridFormat::kShort}) {
    const std::string which = format == TextGridFormat::kLong ? "long" : "short";
    SCOPED_TRACE(which);
    const fs::path path = dir / (which + ".TextGrid");
    WriteTextGrid(doc, path, format);
    const TierDocument ours = ReadTextGrid(path);
    // The partial tier comes back padded; every other tier exactly as written.
    ASSERT_EQ(ours.num_tiers(), doc.num_tiers());
    for (size_t i = 0; i + 1 < doc.num_tiers(); ++i) {
      EXPECT_EQ(ours.TierName(i), doc.TierName(i));
      if (doc.IsIntervalTier(i)) {
        EXPECT_EQ(ours.interval_tier(i), doc.interval_tier(i));
      } else {
        EXPECT_EQ(ours.point_tier(i), doc.point_tier(i));
      }
    }
    EXPECT_EQ(ours.interval_tier(4).size(), 4u);

    int status = 0;
    const std::string printout = RunPraat(path, &status);
    ASSERT_EQ(status, 0) << printout;
    EXPECT_EQ(printout, ExpectedPrintout(ours));
  }
}

TEST(TextGridPraat, PraatReadsTheFixturesAsWeDo) {
  if (!fs::exists(kPraat)) {
    GTEST_SKIP() << kPraat << " is not installed (apt-get install praat); cannot compare with Praat";
  }
  for (const char* name :
       {"praat_long.TextGrid", "praat_short.TextGrid", "praat_utf16_long.TextGrid", "praat_utf16_short.TextGrid"}) {
    SCOPED_TRACE(name);
    const fs::path path = SegmentationDataDir() / name;
    int status = 0;
    const std::string printout = RunPraat(path, &status);
    ASSERT_EQ(status, 0) << printout;
    EXPECT_EQ(printout, ExpectedPrintout(ReadTextGrid(path)));
  }
}

}  // namespace
}  // namespace facework
