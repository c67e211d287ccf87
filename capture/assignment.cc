#include "capture/assignment.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

#include "core/error.h"

namespace facework {
namespace {

int Find(std::vector<int>& parent, int x) {
  while (parent[x] != x) {
    parent[x] = parent[parent[x]];
    x = parent[x];
  }
  return x;
}

// Dense Hungarian for n <= m (rows <= columns), costs a[i][j] (i, j from 1):
// the potentials formulation with shortest augmenting paths, O(n^2 m).
std::vector<int> Hungarian(const std::vector<std::vector<double>>& a, int n, int m) {
  const double inf = std::numeric_limits<double>::infinity();
  std::vector<double> u(n + 1, 0.0), v(m + 1, 0.0);
  std::vector<int> p(m + 1, 0), way(m + 1, 0);
  for (int i = 1; i <= n; ++i) {
    p[0] = i;
    int j0 = 0;
    std::vector<double> minv(m + 1, inf);
    std::vector<char> used(m + 1, 0);
    do {
      used[j0] = 1;
      const int i0 = p[j0];
      double delta = inf;
      int j1 = 0;
      for (int j = 1; j <= m; ++j) {
        if (used[j]) continue;
        const double cur = a[i0][j] - u[i0] - v[j];
        if (cur < minv[j]) {
          minv[j] = cur;
          way[j] = j0;
        }
        if (minv[j] < delta) {
          delta = minv[j];
          j1 = j;
        }
      }
      for (int j = 0; j <= m; ++j) {
        if (used[j]) {
          u[p[j]] += delta;
          v[j] -= delta;
        } else {
          minv[j] -= delta;
        }
      }
      j0 = j1;
    } while (p[j0] != 0);
    do {
      const int j1 = way[j0];
      p[j0] = p[j1];
      j0 = j1;
    } while (j0 != 0);
  }
  std::vector<int> row_to_col(n + 1, 0);
  for (int j = 1; j <= m; ++j) {
    if (p[j] != 0) row_to_col[p[j]] = j;
  }
  return row_to_col;
}

}  // namespace

std::vector<int> SolveSparseAssignment(int num_rows, int num_cols, const std::vector<AssignmentEdge>& edges) {
  std::vector<int> result(num_rows, -1);
  if (edges.empty()) return result;
  // Union-find over rows [0, num_rows) and columns [num_rows, num_rows + num_cols).
  std::vector<int> parent(num_rows + num_cols);
  std::iota(parent.begin(), parent.end(), 0);
  double max_cost = 0.0;
  for (const AssignmentEdge& e : edges) {
    FACEWORK_CHECK(e.row >= 0 && e.row < num_rows && e.col >= 0 && e.col < num_cols);
    FACEWORK_CHECK_MSG(std::isfinite(e.cost) && e.cost >= 0, "assignment cost ", e.cost);
    max_cost = std::max(max_cost, e.cost);
    const int a = Find(parent, e.row), b = Find(parent, num_rows + e.col);
    if (a != b) parent[std::max(a, b)] = std::min(a, b);
  }
  // Group the edges by component, in order of the component's root.
  std::vector<int> order(edges.size());
  std::iota(order.begin(), order.end(), 0);
  std::vector<int> root(edges.size());
  for (size_t k = 0; k < edges.size(); ++k) root[k] = Find(parent, edges[k].row);
  std::stable_sort(order.begin(), order.end(), [&](int x, int y) { return root[x] < root[y]; });
  // A missing pair costs more than any set of real ones, so that the most
  // pairs are made first.
  const double missing = (max_cost + 1.0) * (static_cast<double>(std::min(num_rows, num_cols)) + 1.0);
  for (size_t begin = 0; begin < order.size();) {
    size_t end = begin;
    while (end < order.size() && root[order[end]] == root[order[begin]]) ++end;
    std::vector<int> rows, cols;
    for (size_t k = begin; k < end; ++k) {
      rows.push_back(edges[order[k]].row);
      cols.push_back(edges[order[k]].col);
    }
    std::sort(rows.begin(), rows.end());
    rows.erase(std::unique(rows.begin(), rows.end()), rows.end());
    std::sort(cols.begin(), cols.end());
    cols.erase(std::unique(cols.begin(), cols.end()), cols.end());
    if (rows.size() == 1 && cols.size() == 1) {
      result[rows[0]] = cols[0];
    } else {
      const bool transpose = rows.size() > cols.size();
      const std::vector<int>& r = transpose ? cols : rows;
      const std::vector<int>& c = transpose ? rows : cols;
      const int n = static_cast<int>(r.size()), m = static_cast<int>(c.size());
      std::vector<std::vector<double>> a(n + 1, std::vector<double>(m + 1, missing));
      for (size_t k = begin; k < end; ++k) {
        const AssignmentEdge& e = edges[order[k]];
        const int ri = static_cast<int>(std::lower_bound(r.begin(), r.end(), transpose ? e.col : e.row) - r.begin());
        const int ci = static_cast<int>(std::lower_bound(c.begin(), c.end(), transpose ? e.row : e.col) - c.begin());
        a[ri + 1][ci + 1] = std::min(a[ri + 1][ci + 1], e.cost);
      }
      const std::vector<int> match = Hungarian(a, n, m);
      for (int i = 1; i <= n; ++i) {
        const int j = match[i];
        if (j == 0 || a[i][j] >= missing) continue;
        if (transpose) {
          result[c[j - 1]] = r[i - 1];
        } else {
          result[r[i - 1]] = c[j - 1];
        }
      }
    }
    begin = end;
  }
  return result;
}

}  // namespace facework
