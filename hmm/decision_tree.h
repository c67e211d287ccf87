#ifndef FACEWORK_HMM_DECISION_TREE_H_
#define FACEWORK_HMM_DECISION_TREE_H_

#include <map>
#include <set>
#include <string>
#include <vector>

#include "hmm/hmm_model.h"
#include "hmm/hmm_statistics.h"
#include "hmm/phone_questions.h"

namespace facework {

// Decision-tree clustering of triphone states (Young, Odell & Woodland
// 1994, "Tree-based state tying for high accuracy acoustic modelling"; HTK's
// HHEd TB, The HTK Book §10.5) with the minimum description length stopping
// rule of HTS (Shinoda & Watanabe 2000, "MDL-based context-dependent subword
// modeling for speech recognition").
//
// As in HTS, there is one tree per emitting state position j (HTS's "{*}[j+2]"),
// grown over the j-th states of all triphones whatever their central phone;
// its questions ask about the left, central and right phone
// (phone_questions.h), so a tree may keep central phones apart (C-
// questions) or share a state between phones that behave alike.
//
// Each triphone state s carries the statistics of an embedded re-estimation
// pass (hmm_statistics.h): occupancy γ_s, Σγo and Σγo². A node S (a set of
// states) pools them, γ_S = Σ_s γ_s and so on, and is modelled by the single
// diagonal Gaussian of maximum likelihood, μ = Σγo / γ_S, v = Σγo² / γ_S - μ²,
// σ² = max(v, floor). The log-likelihood of the node's frames under it is
//   L(S) = -1/2 Σ_d γ_S (log(2π σ²_d) + v_d / σ²_d)
// (= -1/2 γ_S (D log 2π + Σ_d log v_d + D) when nothing is floored; Odell
// 1995, eq. 4.15). A question q splits S into S_yes and S_no with the gain
//   ΔL(q) = L(S_yes) + L(S_no) - L(S) >= 0.
// The best question of a leaf is the one of largest gain among those whose
// children both have an occupancy of at least min_leaf_occupancy frames
// (the first such question in question order on ties). The leaf is split
// when that gain is at least the MDL threshold of its tree
//   T = mdl_factor · (K / 2) · log(Γ),   K = 2 D,
// where K is the number of free parameters one more leaf adds (a mean and a
// variance per dimension, D = vector_size) and Γ the occupancy of the tree's
// root: the description length of the tree, -L + (K/2) · (number of
// leaves) · log Γ, then decreases (Shinoda & Watanabe 2000, eq. 14; HTS's
// HHEd -m with mdl_factor its -a factor). mdl_factor = 1 is the MDL
// criterion itself; smaller values give larger trees. The threshold does
// not depend on the leaf, so growing depth-first gives the same tree as
// HTS's best-first order.
//
// Variance floor: floor_d = variance_floor_fraction × the variance of
// dimension d pooled over the statistics of every triphone state of every
// position (that is the global variance of the frames they cover, as HCompV
// and hmm_training.h compute it), and at least 1e-10.

// One node of a tree: a question with its two subtrees, or a leaf naming
// the shared state (an HMM set's ~s macro) of the contexts that reach it.
struct DecisionTreeNode {
  int question = -1;  // index into StateTyingTrees::questions; -1 for a leaf
  int no = -1;        // index of the "no" child in DecisionTree::nodes
  int yes = -1;       // index of the "yes" child
  std::string leaf;   // leaves only: the name of the shared state

  bool is_leaf() const { return question < 0; }
  bool operator==(const DecisionTreeNode& other) const {
    return question == other.question && no == other.no && yes == other.yes && leaf == other.leaf;
  }
};

// The tree of one emitting state position; nodes[0] is the root, children
// come after their parent.
struct DecisionTree {
  int state_position = 0;  // 0-based emitting state (HTS/HTK number it j + 2)
  std::vector<DecisionTreeNode> nodes;

  int NumLeaves() const;
  bool operator==(const DecisionTree& other) const {
    return state_position == other.state_position && nodes == other.nodes;
  }
};

// The trees of a model set, one per state position 0..N-1 in order, and the
// questions they ask.
struct StateTyingTrees {
  std::vector<PhoneQuestion> questions;
  std::vector<DecisionTree> trees;
  // The duration tree (HTS's tree-dur.inf; no nodes: none), grown by
  // TieTriphoneDurations() over the triphones' state-duration vectors, and
  // the duration models of its leaves, by leaf name.
  DecisionTree duration_tree;
  std::map<std::string, std::vector<DurationGaussian>> duration_leaves;

  int num_states() const { return static_cast<int>(trees.size()); }
  // The phone set: QuestionPhones(questions).
  std::set<std::string> Phones() const;

  // The shared state of every emitting state of the triphone "l-c+r": the
  // leaf that each tree reaches by answering its questions about l, c and
  // r. Any triphone whose phones are in Phones() (l and r may be the edge
  // "x") gets one, seen in training or not. Throws facework::Error naming
  // the triphone and listing its unknown phones, or saying it is not of the
  // form "l-c+r".
  std::vector<std::string> LeafNames(const std::string& triphone) const;
  // The duration tree's leaf of a triphone; throws as LeafNames(), and
  // facework::InternalError when there is no duration tree.
  std::string DurationLeafName(const std::string& triphone) const;
  bool has_duration_tree() const { return !duration_tree.nodes.empty(); }

  // Fills duration_leaves from the triphones of a set whose durations were
  // tied by this duration tree (each leaf takes the durations of the first
  // triphone that reaches it), for a set read back from its files. Throws
  // facework::Error naming a leaf that no triphone of the set reaches, or
  // two triphones of one leaf whose durations differ.
  void RestoreDurationLeaves(const HmmModelSet& set);

  // Throws facework::Error when there are no trees, the positions are not
  // 0, 1, ..., a tree is empty or has a child index that is not after its
  // parent or is used twice, a question index is out of range, a leaf has
  // an empty name, or two leaves share a name (in all the trees, the
  // duration tree included); or when the duration tree has a leaf without
  // an entry in duration_leaves, or one with another number of states than
  // the trees.
  void Check() const;

  bool operator==(const StateTyingTrees& other) const {
    return questions == other.questions && trees == other.trees && duration_tree == other.duration_tree &&
           duration_leaves == other.duration_leaves;
  }
};

struct StateTyingOptions {
  // The factor of the MDL threshold (HTS's -a; > 0). 1: MDL itself.
  double mdl_factor = 1.0;
  // Least occupancy [frames] of a leaf (HHEd's RO/TB outlier threshold);
  // a split that leaves less on either side is not considered (>= 0).
  double min_leaf_occupancy = 10.0;
  // Variance floor as a fraction of the global variance (see above); in
  // [0, 1). Use the value of training so that leaves are floored alike.
  double variance_floor_fraction = 0.01;
  // Leaf names are StrCat(leaf_name_prefix, "s", j + 2, "_", k), j the state
  // position and k = 1, 2, ... in depth-first order (HTS's "mcep_s2_1"
  // with prefix "mcep_").
  std::string leaf_name_prefix;
  // Threads over the trees (<= 0: all cores); results do not depend on it.
  int num_threads = 1;

  // Throws facework::Error naming the bad field.
  void Check() const;
};

// What clustering did, per tree.
struct StateTyingSummary {
  struct Tree {
    int num_contexts = 0;        // triphone states with data at this position
    int num_leaves = 0;          // shared states
    double occupancy = 0;        // Γ [frames]
    double mdl_threshold = 0;    // T [nats]
    double log_likelihood_untied = 0;  // Σ_s L({s}) over the contexts [nats]
    double log_likelihood_root = 0;    // L(all contexts)
    double log_likelihood_tied = 0;    // Σ over leaves
  };
  std::vector<Tree> trees;
  int num_tied_states = 0;  // Σ num_leaves
  double seconds = 0;
};

// Ties the triphone states of *set by growing a tree per state position
// (see above) from stats, the statistics of an embedded pass over *set
// (AccumulateEmbedded() in hmm_training.h). Triphones are the models named
// "l-c+r"; all must have the same number of states N, which gives N trees,
// and their own (untied) states. Afterwards every triphone's states are the
// leaves it reaches, each leaf one pooled state named as in the options
// whose Gaussian is the leaf's maximum-likelihood Gaussian (floored); so
// the MMF writer emits one ~s macro per leaf. Other models (phones), their
// states, every transition matrix and every duration model stay as they
// were; the pool loses the triphones' former states and is numbered in
// order of first use by the models, as the MMF reader numbers it (a tied set
// written with WriteHtkMmf() reads back equal). Every leaf is in the pool:
// it holds the data of triphones of the set, which use it. Triphones without
// statistics (unseen in the pass) get the leaves their contexts reach.
//
// Throws facework::Error when the set has no triphone, triphones differ in
// their number of states, a triphone state is shared with another model or
// position, no triphone state has statistics, a triphone's phones are not
// in the question set (listing them), or the options are invalid.
StateTyingTrees TieTriphoneStates(const HmmStatistics& stats, const std::vector<PhoneQuestion>& questions,
                                  const StateTyingOptions& options, HmmModelSet* set,
                                  StateTyingSummary* summary = nullptr);

// Decision-tree clustering of the triphones' duration models (HTS's
// duration tree: Yoshimura et al. 1998, "Duration modeling for HMM-based
// speech synthesis"): one tree over the N-dimensional vectors of state
// durations, each triphone one context with the duration statistics of an
// embedded pass (HmmStatistics::durations: occurrences, Σd, Σd²), grown with
// the same questions, gain and MDL rule as the state trees, K = 2 N and Γ
// the number of occurrences; a leaf needs min_leaf_occurrences on each side
// of its split. Every triphone of *set, with statistics or not, then takes
// the durations of its leaf (the leaf's ML Gaussian, variance floored at
// variance_floor frames²); its states and matrices are unchanged. Returns
// trees with the duration tree and its leaves set (leaves named
// "<prefix>dur_s2_k"); the state trees are left as they were. Rare contexts
// share the durations of contexts alike; unseen ones get them too (through
// AddTriphoneModels()) instead of their central phone's.
struct DurationTyingOptions {
  double mdl_factor = 1.0;            // as StateTyingOptions
  double min_leaf_occurrences = 3.0;  // >= 0
  double variance_floor = 1.0;        // frames², > 0 (HmmTrainingOptions::duration_variance_floor)
  std::string leaf_name_prefix;
  void Check() const;
};
struct DurationTyingSummary {
  int num_contexts = 0;  // triphones with duration statistics
  int num_leaves = 0;
  double occurrences = 0;
};
void TieTriphoneDurations(const HmmStatistics& stats, const DurationTyingOptions& options, HmmModelSet* set,
                          StateTyingTrees* trees, DurationTyingSummary* summary = nullptr);

// Gives *set a model for every triphone of `triphones` it does not have yet
// (HTS's synthesis-time lookup of unseen contexts; HHEd's AU command): its
// states are the pooled states named by trees.LeafNames(), its transition
// matrix that of the model of its central phone in *set (the phone model,
// which CloneTriphones() keeps), its durations those of its duration-tree
// leaf or, without a duration tree, its central phone's. Returns the number of models
// added. Throws facework::Error, before changing *set, listing every
// triphone with phones outside the trees' phone set (and those phones), or
// names that are not "l-c+r", leaves that have no state of that name in *set,
// and central phones without a model.
int AddTriphoneModels(const StateTyingTrees& trees, const std::vector<std::string>& triphones, HmmModelSet* set);

// The model of name in *set, added by AddTriphoneModels() if missing;
// returns its index. Throws as AddTriphoneModels().
int FindOrAddTriphoneModel(const StateTyingTrees& trees, const std::string& name, HmmModelSet* set);

}  // namespace facework

#endif  // FACEWORK_HMM_DECISION_TREE_H_
