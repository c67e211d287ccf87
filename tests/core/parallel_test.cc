#include "core/parallel.h"

#include <atomic>
#include <stdexcept>
#include <thread>
#include <vector>

#include <gtest/gtest.h>

#include "core/error.h"
#include "core/job.h"
#include "core/random.h"

namespace facework {
namespace {

std::vector<double> Work(int threads) {
  std::vector<double> out(1000);
  ParallelFor(0, 1000, threads, [&](int64_t i) {
    Rng rng(DeriveSeed(42, static_cast<uint64_t>(i)));
    double s = 0;
    for (int k = 0; k < 100; ++k) s += rng.Normal();
    out[i] = s;
  });
  return out;
}

TEST(ParallelFor, IdenticalForAnyThreadCount) {
  const std::vector<double> one = Work(1);
  EXPECT_EQ(Work(2), one);
  EXPECT_EQ(Work(7), one);
  EXPECT_EQ(Work(0), one);
}

TEST(ParallelFor, EveryIndexOnce) {
  std::vector<std::atomic<int>> hits(257);
  ParallelFor(3, 260, 4, [&](int64_t i) { hits[i - 3]++; });
  for (const auto& h : hits) EXPECT_EQ(h.load(), 1);
  int calls = 0;
  ParallelFor(5, 5, 4, [&](int64_t) { ++calls; });
  EXPECT_EQ(calls, 0);
}

TEST(ParallelFor, RethrowsLowestFailingIndex) {
  for (int threads : {1, 3}) {
    try {
      ParallelFor(0, 100, threads, [](int64_t i) {
        if (i == 10 || i == 11) throw Error("item " + std::to_string(i));
      });
      FAIL() << "no exception";
    } catch (const Error& e) {
      // The lowest failing index among those that ran; index 10 always runs
      // before the pool stops since items are handed out in order.
      EXPECT_STREQ(e.what(), "item 10");
    }
  }
}

TEST(JobControl, ProgressAndCancel) {
  std::vector<JobProgress> seen;
  JobControl job([&](const JobProgress& p) { seen.push_back(p); });
  job.Begin("stage", 3);
  job.Advance();
  job.Advance(2);
  ASSERT_EQ(seen.size(), 3u);
  EXPECT_EQ(seen.back().done, 3);
  EXPECT_EQ(seen.back().total, 3);
  EXPECT_EQ(seen.back().stage, "stage");
  job.RequestCancel();
  EXPECT_THROW(job.Advance(), Cancelled);
  EXPECT_THROW(job.Begin("next", 1), Cancelled);
}

TEST(JobControl, CancelStopsParallelWork) {
  JobControl job;
  std::atomic<int> done{0};
  EXPECT_THROW(ParallelFor(0, 100000, 2, [&](int64_t i) {
                 if (i == 50) job.RequestCancel();
                 job.Advance();
                 done++;
               }),
               Cancelled);
  EXPECT_LT(done.load(), 100000);
}

TEST(AppendInParallel, SameTextForAnyThreadCountAndChunk) {
  const auto format = [](int64_t i, std::string* out) { *out += std::to_string(i * i) + (i % 7 ? "," : "\n"); };
  std::string expected = "head:";
  for (int64_t i = 0; i < 1000; ++i) format(i, &expected);
  for (const int threads : {1, 2, 5}) {
    for (const int64_t chunk : {1, 7, 256, 1000, 5000}) {
      std::vector<int64_t> done;
      JobControl job([&](const JobProgress& p) { done.push_back(p.done); });
      job.Begin("formatting", 1000);
      std::string text = "head:";
      AppendInParallel(1000, threads, job, format, &text, chunk);
      EXPECT_EQ(text, expected) << threads << " threads, chunks of " << chunk;
      ASSERT_FALSE(done.empty());
      EXPECT_EQ(done.back(), 1000);
    }
  }
  std::string none = "x";
  AppendInParallel(0, 2, NullJob(), format, &none);
  EXPECT_EQ(none, "x");
}

TEST(AppendInParallel, CancelledLeavesTheTextAsItWas) {
  JobControl job;
  std::string text = "kept";
  EXPECT_THROW(AppendInParallel(
                   100000, 2, job,
                   [&](int64_t i, std::string* out) {
                     if (i == 300) job.RequestCancel();
                     *out += 'a';
                   },
                   &text, 16),
               Cancelled);
  EXPECT_EQ(text, "kept");
}

TEST(Check, ThrowsInternalError) {
  EXPECT_THROW(FACEWORK_CHECK(1 + 1 == 3), InternalError);
  try {
    FACEWORK_CHECK_EQ(2, 3);
    FAIL() << "no exception";
  } catch (const InternalError& e) {
    EXPECT_NE(std::string(e.what()).find("(2 vs 3)"), std::string::npos) << e.what();
  }
  EXPECT_NO_THROW(FACEWORK_CHECK_LT(1, 2));
}

TEST(Rng, Deterministic) {
  Rng a(5), b(5), c(6);
  for (int i = 0; i < 10; ++i) {
    const uint64_t x = a.NextU64();
    EXPECT_EQ(x, b.NextU64());
    EXPECT_NE(x, c.NextU64());
  }
  // Moments of the normal draw.
  Rng r(1);
  double s = 0, s2 = 0;
  const int n = 200000;
  for (int i = 0; i < n; ++i) {
    const double x = r.Normal();
    s += x;
    s2 += x * x;
  }
  EXPECT_NEAR(s / n, 0.0, 0.01);
  EXPECT_NEAR(s2 / n, 1.0, 0.01);
}

}  // namespace
}  // namespace facework
