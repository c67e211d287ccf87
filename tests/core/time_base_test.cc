#include "core/time_base.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/error.h"

namespace facework {
namespace {

TEST(TimeBase, Nominal) {
  const TimeBase tb(100.0, 0.5);
  EXPECT_DOUBLE_EQ(tb.SecondsAt(0), 0.5);
  EXPECT_DOUBLE_EQ(tb.SecondsAt(150), 2.0);
  EXPECT_DOUBLE_EQ(tb.FrameAt(2.0), 150.0);
  EXPECT_EQ(tb.NearestFrame(0.514), 1);
  EXPECT_EQ(tb.NearestFrame(0.516), 2);
  EXPECT_EQ(tb.FloorFrame(0.519), 1);
  EXPECT_EQ(tb.CeilFrame(0.511), 2);
  EXPECT_EQ(tb.FramesIn(0.5, 0.6), 10);
  EXPECT_EQ(tb.FramesIn(0.6, 0.5), 0);
  EXPECT_EQ(tb.NearestFrame(0.4), -10);
}

TEST(TimeBase, RoundTrip) {
  // Rates that are not exact in binary (29.97, 59.94) and a large offset.
  for (const double rate : {100.0, 29.97, 59.94, 48000.0, 7.0}) {
    for (const double offset : {0.0, -3.25, 1234.5678}) {
      const TimeBase tb(rate, offset);
      for (int64_t i = -1000; i < 200000; i += 37) {
        const double t = tb.SecondsAt(static_cast<double>(i));
        ASSERT_EQ(tb.NearestFrame(t), i) << rate << " " << offset;
        ASSERT_EQ(tb.FloorFrame(t), i) << rate << " " << offset;
        ASSERT_EQ(tb.CeilFrame(t), i) << rate << " " << offset;
        ASSERT_NEAR(tb.FrameAt(t), static_cast<double>(i), 1e-6);
      }
      for (double t = offset - 1.0; t < offset + 50.0; t += 0.0137) {
        ASSERT_NEAR(tb.SecondsAt(tb.FrameAt(t)), t, 1e-9);
      }
    }
  }
}

TEST(TimeBase, InvalidInput) {
  EXPECT_THROW(TimeBase(0.0), Error);
  EXPECT_THROW(TimeBase(-25.0), Error);
  EXPECT_THROW(TimeBase(std::nan("")), Error);
  EXPECT_THROW(TimeBase(100.0, std::numeric_limits<double>::infinity()), Error);
  try {
    TimeBase(0.0);
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("got 0"), std::string::npos) << e.what();
  }
}

TEST(TimeBase, Equality) {
  EXPECT_EQ(TimeBase(100, 1), TimeBase(100, 1));
  EXPECT_NE(TimeBase(100, 1), TimeBase(100, 2));
  EXPECT_NE(TimeBase(100, 1), TimeBase(50, 1));
}

}  // namespace
}  // namespace facework
