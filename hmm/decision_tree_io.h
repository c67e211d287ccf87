#ifndef FACEWORK_HMM_DECISION_TREE_IO_H_
#define FACEWORK_HMM_DECISION_TREE_IO_H_

#include <filesystem>
#include <string>
#include <string_view>

#include "hmm/decision_tree.h"
#include "hmm/hmm_model.h"

namespace facework {

// State-tying trees as text, in the layout of the tree files of HTK's HHEd
// (ST command) and HTS (trees.inf, read by HTS_engine):
//
//   QS "L-bilabial" { "b-*","m-*","p-*" }
//   QS "C-bilabial" { "*-b+*","*-m+*","*-p+*" }
//   QS "R-bilabial" { "*+b","*+m","*+p" }
//   ...
//   {*}[2]
//   {
//      0 "C-silence"                -1          "s2_1"
//     -1 "R-bilabial"               "s2_2"      "s2_3"
//   }
//
//   {*}[3]
//      "s3_1"
//
// One QS line per question, its patterns "l-*" (left phone l), "*-c+*"
// (central phone c) or "*+r" (right phone r), all of one position. Then one
// tree per state position, headed {*}[n] for emitting state n = j + 2: a
// single quoted leaf name, or a braced list of nodes, one per line,
// "id question no yes", the root 0, other internal nodes -1, -2, ... in
// depth-first order, and each child an internal node's id or a quoted leaf
// name (the "no" branch first, as HTS). The file names no phone set: on
// reading, the phone set is the phones the patterns name (QuestionPhones()),
// which is the whole phone set for questions from MakePhoneQuestions().
//
// Reading accepts unquoted patterns and names, comments from "//" to the end
// of the line, and any white space; trees come back in canonical order
// (preorder, "no" before "yes") and pass StateTyingTrees::Check().
// Errors: facework::Error "<name>:<line>: expected ..., got ...", and for a
// node asking a question no QS defines, a node referenced twice or never
// defined, a pattern of another form or a question mixing positions.
std::string FormatStateTyingTrees(const StateTyingTrees& trees);
StateTyingTrees ParseStateTyingTrees(std::string_view text, const std::string& name_for_errors);

// Atomic write (core/atomic_file.h) and read; errors name the path.
void WriteStateTyingTrees(const StateTyingTrees& trees, const std::filesystem::path& path);
StateTyingTrees ReadStateTyingTrees(const std::filesystem::path& path);

// The duration tree alone (StateTyingTrees::duration_tree), in the same
// layout, as HTS keeps it apart (tree-dur.inf): the QS lines and one tree
// {*}[2]. Its leaves' durations live in the model set (the tied triphones'
// durations, in the duration MMF), so reading restores them from `set`
// (StateTyingTrees::RestoreDurationLeaves()). Reading throws
// facework::Error naming the path when the file is malformed, holds other
// than one tree, asks other questions than trees->questions, or does not
// fit set; *trees is then unchanged.
std::string FormatDurationTree(const StateTyingTrees& trees);
void WriteDurationTree(const StateTyingTrees& trees, const std::filesystem::path& path);
void ReadDurationTree(const std::filesystem::path& path, const HmmModelSet& set, StateTyingTrees* trees);

}  // namespace facework

#endif  // FACEWORK_HMM_DECISION_TREE_IO_H_
