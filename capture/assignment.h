#ifndef FACEWORK_CAPTURE_ASSIGNMENT_H_
#define FACEWORK_CAPTURE_ASSIGNMENT_H_

#include <vector>

namespace facework {

// A permitted pairing of row `row` with column `col` at a cost.
struct AssignmentEdge {
  int row = 0;
  int col = 0;
  double cost = 0.0;
};

// Minimum-cost assignment on a sparse bipartite graph: each row gets at most
// one column and each column at most one row, maximising first the number of
// pairs and then minimising their total cost, over the permitted edges only
// (a gate leaves most pairs out). The graph is split into connected
// components, each solved exactly by the Hungarian method (shortest
// augmenting paths, Kuhn 1955 / Jonker & Volgenant 1987), so the work follows
// the size of the ambiguous groups rather than of the whole problem.
// Returns the column of each row, or -1. Deterministic: ties go to the lower
// index. Edges with a negative or non-finite cost are an InternalError.
std::vector<int> SolveSparseAssignment(int num_rows, int num_cols, const std::vector<AssignmentEdge>& edges);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_ASSIGNMENT_H_
