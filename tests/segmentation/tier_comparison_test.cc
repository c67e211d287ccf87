#include "segmentation/tier_comparison.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/error.h"
#include "segmentation/phone_classes.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

// A synthetic utterance with known lags: gesture boundaries are the acoustic
// ones shifted by a known offset per boundary.
const std::vector<std::string> kLabels = {"_", "b", "a", "p", "i", "_"};
const std::vector<double> kAcoustic = {0.0, 0.3, 0.38, 0.5, 0.58, 0.7, 1.0};
const std::vector<double> kOffsets = {0.0, -0.04, -0.02, -0.03, -0.01, 0.02, 0.0};

IntervalTier Acoustic() { return IntervalTier::FromBoundaries("phones", kAcoustic, kLabels); }

IntervalTier Gestural() {
  std::vector<double> b;
  for (size_t i = 0; i < kAcoustic.size(); ++i) b.push_back(kAcoustic[i] + kOffsets[i]);
  return IntervalTier::FromBoundaries("gestural", b, kLabels);
}

TEST(ComputeOffsetStatistics, Nominal) {
  const OffsetStatistics s = ComputeOffsetStatistics({3.0, 1.0, 2.0, 6.0});
  EXPECT_EQ(s.count, 4u);
  EXPECT_DOUBLE_EQ(s.mean_s, 3.0);
  EXPECT_DOUBLE_EQ(s.sd_s, std::sqrt(14.0 / 3.0));
  EXPECT_DOUBLE_EQ(s.median_s, 2.5);
  EXPECT_EQ(s.min_s, 1.0);
  EXPECT_EQ(s.max_s, 6.0);
  EXPECT_EQ(ComputeOffsetStatistics({}).count, 0u);
  EXPECT_EQ(ComputeOffsetStatistics({5.0}).sd_s, 0.0);
  EXPECT_EQ(ComputeOffsetStatistics({5.0, 1.0, 3.0}).median_s, 3.0);
}

TEST(CompareTiers, RecoversKnownOffsets) {
  TierComparisonOptions options;
  options.phone_classes = {{"b", "bilabial"}, {"p", "bilabial"}, {"a", "vowel"}, {"i", "vowel"}, {"_", "silence"}};
  const TierComparison c = CompareTiers(Acoustic(), Gestural(), options);
  ASSERT_EQ(c.boundaries.size(), kAcoustic.size());
  for (size_t b = 0; b < kAcoustic.size(); ++b) EXPECT_NEAR(c.boundaries[b].offset_s, kOffsets[b], 1e-12) << b;
  EXPECT_EQ(c.boundaries[1].left_label, "_");
  EXPECT_EQ(c.boundaries[1].right_label, "b");
  EXPECT_EQ(c.boundaries.back().right_label, "");
  ASSERT_EQ(c.segments.size(), kLabels.size());
  const SegmentComparison& b = c.segments[1];
  EXPECT_EQ(b.phone_class, "bilabial");
  EXPECT_EQ(b.position, SegmentPosition::kInitial);
  EXPECT_NEAR(b.start_offset_s, -0.04, 1e-12);
  EXPECT_NEAR(b.end_offset_s, -0.02, 1e-12);
  EXPECT_NEAR(b.duration_change_s, 0.02, 1e-12);
  EXPECT_EQ(c.segments[0].position, SegmentPosition::kPause);
  EXPECT_EQ(c.segments[2].position, SegmentPosition::kMedial);
  EXPECT_EQ(c.segments[4].position, SegmentPosition::kFinal);
  // By class: bilabials start 40 and 30 ms early.
  ASSERT_EQ(c.by_class.size(), 3u);
  EXPECT_EQ(c.by_class[0].group, "bilabial");
  EXPECT_EQ(c.by_class[0].start_offset.count, 2u);
  EXPECT_NEAR(c.by_class[0].start_offset.mean_s, -0.035, 1e-12);
  EXPECT_NEAR(c.by_class[0].start_offset.sd_s, std::sqrt(2 * 0.005 * 0.005), 1e-12);
  // By position: initial, medial, final, pause.
  ASSERT_EQ(c.by_position.size(), 4u);
  EXPECT_EQ(c.by_position[0].group, "initial");
  EXPECT_EQ(c.by_position[3].group, "pause");
  EXPECT_EQ(c.by_position[3].start_offset.count, 2u);
  EXPECT_EQ(c.all.start_offset.count, 6u);
  EXPECT_EQ(c.by_class_and_position[0].group, "bilabial/initial");
  // CSV outputs.
  const std::string csv = FormatSegmentComparisonCsv(c, "utt1");
  EXPECT_EQ(csv.substr(0, csv.find('\n')),
            "utterance,index,label,class,position,acoustic_start_s,acoustic_end_s,gestural_start_s,gestural_end_s,"
            "start_offset_s,end_offset_s,duration_change_s");
  EXPECT_NE(csv.find("\nutt1,1,b,bilabial,initial,0.3,0.38,0.26,0.36,"), std::string::npos) << csv;
  const std::string stats = FormatComparisonStatisticsCsv(c);
  EXPECT_NE(stats.find("\nclass,bilabial,start_offset,2,-0.035"), std::string::npos) << stats;
}

TEST(CompareTiers, UnknownClasses) {
  const TierComparison c = CompareTiers(Acoustic(), Gestural());
  EXPECT_EQ(c.by_class.size(), 1u);
  EXPECT_EQ(c.by_class[0].group, "unknown");
  TierComparisonOptions options;
  options.phone_classes = {{"b", "bilabial"}};
  options.require_classes = true;
  EXPECT_EQ(ErrorMessage([&] { CompareTiers(Acoustic(), Gestural(), options); }),
            "tier \"phones\": segment 1: expected a label of the phone set, got \"_\" (no class)");
}

TEST(CompareTiers, MismatchNamesTheFirstDifference) {
  std::vector<std::string> labels = kLabels;
  labels[3] = "m";
  const IntervalTier other = IntervalTier::FromBoundaries("gestural", Gestural().Boundaries(), labels);
  EXPECT_EQ(ErrorMessage([&] { CompareTiers(Acoustic(), other); }),
            "comparing tier \"phones\" with tier \"gestural\": expected the same label sequence, got a first mismatch "
            "at segment 4: acoustic \"p\" (0.5-0.58 s) vs gestural \"m\" (0.47-0.57 s)");
  const IntervalTier shorter = IntervalTier::FromBoundaries("gestural", {0.0, 0.3}, {"_"});
  EXPECT_NE(ErrorMessage([&] { CompareTiers(Acoustic(), shorter); }).find("got 6 acoustic and 1 gestural segments"),
            std::string::npos);
  EXPECT_THROW(CompareTiers(IntervalTier(), shorter), Error);
}

TEST(PoolComparisons, Nominal) {
  const TierComparison one = CompareTiers(Acoustic(), Gestural());
  const TierComparison pooled = PoolComparisons({one, one});
  EXPECT_EQ(pooled.segments.size(), 12u);
  EXPECT_EQ(pooled.all.start_offset.count, 12u);
  EXPECT_NEAR(pooled.all.start_offset.mean_s, one.all.start_offset.mean_s, 1e-15);
}

TEST(PhoneClasses, SpeakerFileAndErrors) {
  const PhoneClassMap classes = ParsePhoneClasses(
      R"({"format": "facework-virtual-speaker", "phones": [
           {"symbol": "p", "class": "bilabial", "duration_ms": 80},
           {"symbol": "a", "class": "unrounded_vowel"}]})",
      "speaker.json");
  EXPECT_EQ(classes.size(), 2u);
  EXPECT_EQ(classes.at("p"), "bilabial");
  EXPECT_EQ(ErrorMessage([] { ParsePhoneClasses("{\"phones\": [\n{\"symbol\": \"p\"}]}", "s.json"); }),
            "s.json:2: expected a member \"class\" in this object");
  EXPECT_EQ(ErrorMessage([] {
              ParsePhoneClasses(
                  "{\"phones\": [{\"symbol\": \"p\", \"class\": \"a\"},\n{\"symbol\": \"p\", \"class\": \"b\"}]}",
                  "s.json");
            }),
            "s.json:2: expected each phone symbol once, got \"p\"");
}

TEST(PhoneClasses, ReadsTheVirtualSpeaker) {
  const PhoneClassMap classes =
      ReadPhoneClasses(std::string(FACEWORK_SOURCE_DIR) + "/samples/data/french_speaker.json");
  EXPECT_EQ(classes.at("_"), "silence");
  EXPECT_EQ(classes.at("i"), "unrounded_vowel");
  EXPECT_GT(classes.size(), 20u);
}

}  // namespace
}  // namespace facework
