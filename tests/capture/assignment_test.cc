#include "capture/assignment.h"

#include <gtest/gtest.h>

#include <functional>
#include <limits>

#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

// Best (pairs, -cost) over all assignments, by exhaustive search.
std::pair<int, double> BruteForce(int rows, int cols, const std::vector<AssignmentEdge>& edges) {
  std::vector<std::vector<double>> cost(rows, std::vector<double>(cols, -1.0));
  for (const AssignmentEdge& e : edges) {
    if (cost[e.row][e.col] < 0 || e.cost < cost[e.row][e.col]) cost[e.row][e.col] = e.cost;
  }
  std::pair<int, double> best{0, 0.0};
  std::vector<char> used(cols, 0);
  std::function<void(int, int, double)> go = [&](int r, int pairs, double total) {
    if (r == rows) {
      if (pairs > best.first || (pairs == best.first && total < best.second - 1e-12)) best = {pairs, total};
      return;
    }
    go(r + 1, pairs, total);
    for (int c = 0; c < cols; ++c) {
      if (used[c] || cost[r][c] < 0) continue;
      used[c] = 1;
      go(r + 1, pairs + 1, total + cost[r][c]);
      used[c] = 0;
    }
  };
  go(0, 0, 0.0);
  return best;
}

TEST(AssignmentTest, MatchesExhaustiveSearch) {
  Rng rng(11);
  for (int trial = 0; trial < 300; ++trial) {
    const int rows = 1 + static_cast<int>(rng.UniformInt(7));
    const int cols = 1 + static_cast<int>(rng.UniformInt(7));
    std::vector<AssignmentEdge> edges;
    for (int r = 0; r < rows; ++r) {
      for (int c = 0; c < cols; ++c) {
        if (rng.Uniform() < 0.35) edges.push_back({r, c, std::floor(rng.Uniform(0, 10))});
      }
    }
    const std::vector<int> match = SolveSparseAssignment(rows, cols, edges);
    ASSERT_EQ(static_cast<int>(match.size()), rows);
    std::vector<int> col_used(cols, 0);
    int pairs = 0;
    double total = 0.0;
    for (int r = 0; r < rows; ++r) {
      if (match[r] < 0) continue;
      ++pairs;
      ASSERT_EQ(col_used[match[r]]++, 0) << "column used twice";
      double c = std::numeric_limits<double>::infinity();
      for (const AssignmentEdge& e : edges) {
        if (e.row == r && e.col == match[r]) c = std::min(c, e.cost);
      }
      ASSERT_TRUE(std::isfinite(c)) << "pair not among the edges";
      total += c;
    }
    const std::pair<int, double> best = BruteForce(rows, cols, edges);
    EXPECT_EQ(pairs, best.first) << "trial " << trial;
    EXPECT_NEAR(total, best.second, 1e-9) << "trial " << trial;
  }
}

TEST(AssignmentTest, PrefersMorePairsOverLowerCost) {
  // Row 0 could take column 0 cheaply, but then row 1 gets nothing.
  const std::vector<int> match = SolveSparseAssignment(2, 2, {{0, 0, 0.0}, {0, 1, 5.0}, {1, 0, 5.0}});
  EXPECT_EQ(match[0], 1);
  EXPECT_EQ(match[1], 0);
}

TEST(AssignmentTest, RejectsBadCosts) {
  EXPECT_THROW(SolveSparseAssignment(1, 1, {{0, 0, -1.0}}), InternalError);
  EXPECT_THROW(SolveSparseAssignment(1, 1, {{0, 2, 1.0}}), InternalError);
  EXPECT_EQ(SolveSparseAssignment(3, 0, {}), std::vector<int>(3, -1));
}

}  // namespace
}  // namespace facework
