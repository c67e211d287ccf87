#include "segmentation/tier.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

IntervalTier Phones() { return IntervalTier::FromBoundaries("phones", {0.0, 0.1, 0.5, 1.2}, {"", "a", "b"}); }

TEST(Interval, Duration) {
  const Interval interval{0.25, 1.0, "x"};
  EXPECT_DOUBLE_EQ(interval.duration_s(), 0.75);
}

TEST(IntervalTier, Nominal) {
  const IntervalTier tier = Phones();
  EXPECT_EQ(tier.name(), "phones");
  ASSERT_EQ(tier.size(), 3u);
  EXPECT_EQ(tier[1].label, "a");
  EXPECT_EQ(tier[1].start_s, 0.1);
  EXPECT_EQ(tier[1].end_s, 0.5);
  EXPECT_EQ(tier.start_s(), 0.0);
  EXPECT_EQ(tier.end_s(), 1.2);
  EXPECT_EQ(tier.Boundaries(), (std::vector<double>{0.0, 0.1, 0.5, 1.2}));
  EXPECT_EQ(tier.Labels(), (std::vector<std::string>{"", "a", "b"}));
  EXPECT_NO_THROW(tier.Check());
  EXPECT_EQ(IntervalTier::FromBoundaries("phones", tier.Boundaries(), tier.Labels()), tier);
}

TEST(IntervalTier, Empty) {
  const IntervalTier tier("t", {});
  EXPECT_TRUE(tier.empty());
  EXPECT_EQ(tier.start_s(), 0.0);
  EXPECT_EQ(tier.end_s(), 0.0);
  EXPECT_TRUE(tier.Boundaries().empty());
  EXPECT_FALSE(tier.IntervalAt(0.0).has_value());
  EXPECT_EQ(IntervalTier::FromBoundaries("t", {}, {}), tier);
  EXPECT_EQ(IntervalTier::FromBoundaries("t", {1.0}, {}), tier);
  EXPECT_EQ(IntervalTier(), IntervalTier("", {}));
}

TEST(IntervalTier, IntervalAt) {
  const IntervalTier tier = Phones();
  EXPECT_EQ(tier.IntervalAt(0.0), 0u);
  EXPECT_EQ(tier.IntervalAt(0.05), 0u);
  EXPECT_EQ(tier.IntervalAt(0.1), 1u);  // a boundary belongs to the interval it starts
  EXPECT_EQ(tier.IntervalAt(0.4999), 1u);
  EXPECT_EQ(tier.IntervalAt(0.5), 2u);
  EXPECT_EQ(tier.IntervalAt(1.2), 2u);  // the last interval owns its end
  EXPECT_FALSE(tier.IntervalAt(-0.001).has_value());
  EXPECT_FALSE(tier.IntervalAt(1.2000001).has_value());
  EXPECT_FALSE(tier.IntervalAt(std::nan("")).has_value());
  EXPECT_FALSE(tier.IntervalAt(std::numeric_limits<double>::infinity()).has_value());
}

TEST(IntervalTier, IntervalAtMatchesLinearSearch) {
  std::vector<double> boundaries;
  std::vector<std::string> labels;
  for (int i = 0; i <= 50; ++i) boundaries.push_back(0.01 * i * i);
  for (int i = 0; i < 50; ++i) labels.push_back(std::to_string(i));
  const IntervalTier tier = IntervalTier::FromBoundaries("t", boundaries, labels);
  for (double t = -0.5; t < 26.0; t += 0.0137) {
    std::optional<size_t> expected;
    for (size_t i = 0; i < tier.size(); ++i) {
      const bool last = i + 1 == tier.size();
      if (tier[i].start_s <= t && (t < tier[i].end_s || (last && t == tier[i].end_s))) {
        expected = i;
      }
    }
    EXPECT_EQ(tier.IntervalAt(t), expected) << "t=" << t;
  }
}

TEST(IntervalTier, InvalidInput) {
  // Overlap, gap, zero and negative durations, NaN: each names tier and interval.
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier("ph", {{0, 1, "a"}, {0.9, 2, "b"}});
            }),
            "tier \"ph\": interval 2: expected start_s = end_s of interval 1 (1), got 0.9 "
            "(overlap)");
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier("ph", {{0, 1, "a"}, {1.5, 2, "b"}});
            }),
            "tier \"ph\": interval 2: expected start_s = end_s of interval 1 (1), got 1.5 (gap)");
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier("ph", {{0, 1, "a"}, {1, 1, "b"}});
            }),
            "tier \"ph\": interval 2: expected end_s > start_s (1), got 1");
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier("ph", {{0, -1, "a"}});
            }),
            "tier \"ph\": interval 1: expected end_s > start_s (0), got -1");
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier("ph", {{std::nan(""), 1, "a"}});
            }),
            "tier \"ph\": interval 1: expected a finite start_s, got nan");
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier("ph", {{0, std::numeric_limits<double>::infinity(), "a"}});
            }),
            "tier \"ph\": interval 1: expected a finite end_s, got inf");
  // Adjacency is exact: 0.1 + 0.2 != 0.3.
  EXPECT_THROW(IntervalTier("ph", {{0, 0.1 + 0.2, "a"}, {0.3, 1, "b"}}), Error);
  EXPECT_EQ(ErrorMessage([] {
              IntervalTier::FromBoundaries("w", {0, 1}, {"a", "b"});
            }),
            "tier \"w\": expected 3 boundaries for 2 labels, got 2");
  EXPECT_THROW(IntervalTier::FromBoundaries("w", {0, 2, 1}, {"a", "b"}), Error);
  EXPECT_THROW(IntervalTier::FromBoundaries("w", {}, {"a"}), Error);
  EXPECT_THROW(Phones()[3], InternalError);
}

TEST(PointTier, Nominal) {
  const PointTier tier("events", {{0.5, "p1"}, {1.7, ""}});
  ASSERT_EQ(tier.size(), 2u);
  EXPECT_EQ(tier[0].label, "p1");
  EXPECT_EQ(tier.start_s(), 0.5);
  EXPECT_EQ(tier.end_s(), 1.7);
  EXPECT_NO_THROW(tier.Check());
  EXPECT_EQ(tier, PointTier("events", {{0.5, "p1"}, {1.7, ""}}));
  EXPECT_NE(tier, PointTier("events", {{0.5, "p1"}, {1.7, "x"}}));
  EXPECT_NE(tier, PointTier("other", {{0.5, "p1"}, {1.7, ""}}));
  EXPECT_THROW(tier[2], InternalError);
}

TEST(PointTier, InvalidInput) {
  EXPECT_EQ(ErrorMessage([] {
              PointTier("ev", {{0.5, "a"}, {0.5, "b"}});
            }),
            "tier \"ev\": point 2: expected time_s > time_s of point 1 (0.5), got 0.5");
  EXPECT_EQ(ErrorMessage([] {
              PointTier("ev", {{0.5, "a"}, {0.25, "b"}});
            }),
            "tier \"ev\": point 2: expected time_s > time_s of point 1 (0.5), got 0.25");
  EXPECT_EQ(ErrorMessage([] {
              PointTier("ev", {{std::nan(""), "a"}});
            }),
            "tier \"ev\": point 1: expected a finite time_s, got nan");
}

TEST(TierDocument, Nominal) {
  TierDocument doc(0.0, 2.0);
  doc.AddTier(Phones());
  doc.AddTier(PointTier("events", {{0.5, "p"}}));
  ASSERT_EQ(doc.num_tiers(), 2u);
  EXPECT_EQ(doc.TierName(0), "phones");
  EXPECT_EQ(doc.TierName(1), "events");
  EXPECT_TRUE(doc.IsIntervalTier(0));
  EXPECT_FALSE(doc.IsIntervalTier(1));
  EXPECT_EQ(doc.interval_tier(0), Phones());
  EXPECT_EQ(doc.point_tier(1).size(), 1u);
  ASSERT_NE(doc.FindIntervalTier("phones"), nullptr);
  EXPECT_EQ(*doc.FindIntervalTier("phones"), Phones());
  EXPECT_EQ(doc.FindIntervalTier("events"), nullptr);  // wrong kind
  EXPECT_EQ(doc.FindIntervalTier("nothing"), nullptr);
  ASSERT_NE(doc.FindPointTier("events"), nullptr);
  EXPECT_EQ(doc.FindPointTier("phones"), nullptr);
  EXPECT_EQ(doc.FindTier("events"), 1u);
  EXPECT_NO_THROW(doc.Check());

  TierDocument same(0.0, 2.0);
  same.AddTier(Phones());
  same.AddTier(PointTier("events", {{0.5, "p"}}));
  EXPECT_EQ(doc, same);
  TierDocument other_range(0.0, 2.5);
  other_range.AddTier(Phones());
  other_range.AddTier(PointTier("events", {{0.5, "p"}}));
  EXPECT_NE(doc, other_range);
  TierDocument other_order(0.0, 2.0);
  other_order.AddTier(PointTier("events", {{0.5, "p"}}));
  other_order.AddTier(Phones());
  EXPECT_NE(doc, other_order);
}

TEST(TierDocument, WrongKindIsInternalError) {
  TierDocument doc(0.0, 2.0);
  doc.AddTier(Phones());
  doc.AddTier(PointTier("events", {}));
  EXPECT_THROW(doc.point_tier(0), InternalError);
  EXPECT_THROW(doc.interval_tier(1), InternalError);
  EXPECT_THROW(doc.interval_tier(2), InternalError);
  EXPECT_THROW(doc.TierName(2), InternalError);
}

TEST(TierDocument, InvalidInput) {
  EXPECT_EQ(ErrorMessage([] { TierDocument(1.0, 0.5); }),
            "tier document: expected a finite range start_s <= end_s, got [1, 0.5]");
  EXPECT_THROW(TierDocument(0.0, std::nan("")), Error);

  TierDocument doc(0.0, 1.0);
  EXPECT_EQ(ErrorMessage([&] { doc.AddTier(Phones()); }),
            "tier \"phones\": expected times within the document's [0, 1] s, got [0, 1.2] s");
  EXPECT_EQ(doc.num_tiers(), 0u);  // nothing was added
  EXPECT_THROW(doc.AddTier(PointTier("ev", {{-0.5, "x"}})), Error);
  doc.AddTier(IntervalTier("a", {{0.25, 0.5, "x"}}));  // a part of the range is fine
  doc.AddTier(IntervalTier("empty", {}));
  EXPECT_EQ(ErrorMessage([&] { doc.AddTier(PointTier("a", {})); }),
            "tier \"a\": expected a tier name not used by an earlier tier, got \"a\"");
  EXPECT_EQ(doc.num_tiers(), 2u);
  EXPECT_NO_THROW(doc.Check());
}

}  // namespace
}  // namespace facework
