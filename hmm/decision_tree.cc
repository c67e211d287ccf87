#include "hmm/decision_tree.h"

#include <chrono>
#include <cmath>
#include <map>
#include <utility>

#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kMinVariance = 1e-10;  // as hmm_training.cc
const double kLog2Pi = std::log(2.0 * 3.14159265358979323846);

StateAccumulator ZeroAccumulator(int64_t size) {
  StateAccumulator a;
  a.sum = Eigen::VectorXd::Zero(size);
  a.sum_squares = Eigen::VectorXd::Zero(size);
  return a;
}

void AddTo(const StateAccumulator& s, StateAccumulator* a) {
  a->occupancy += s.occupancy;
  a->sum += s.sum;
  a->sum_squares += s.sum_squares;
}

// L(S) of the header: the log-likelihood of the node's frames under its own
// maximum-likelihood Gaussian, variances floored.
double NodeLogLikelihood(const StateAccumulator& a, const Eigen::VectorXd& floor) {
  if (!(a.occupancy > 0.0)) return 0.0;
  double total = 0;
  for (int64_t d = 0; d < a.sum.size(); ++d) {
    const double mean = a.sum[d] / a.occupancy;
    const double v = std::max(0.0, a.sum_squares[d] / a.occupancy - mean * mean);
    const double variance = v > floor[d] ? v : floor[d];
    total += a.occupancy * (kLog2Pi + std::log(variance) + v / variance);
  }
  return -0.5 * total;
}

DiagonalGaussian NodeGaussian(const StateAccumulator& a, const Eigen::VectorXd& floor) {
  DiagonalGaussian g;
  g.mean = a.sum / a.occupancy;
  g.variance = (a.sum_squares / a.occupancy - g.mean.cwiseProduct(g.mean)).cwiseMax(floor);
  return g;
}

// One triphone state with data at the position of the tree being grown.
struct Item {
  TriphoneContext context;
  const StateAccumulator* stats;
};

// A grown tree and the Gaussians of its leaves, in leaf order.
struct GrownTree {
  DecisionTree tree;
  std::vector<DiagonalGaussian> leaves;
  StateTyingSummary::Tree summary;
};

// How a tree grows: the MDL factor, the least occupancy of a leaf, and the
// stem of its leaves' names (leaf k is StrCat(stem, "_", k)).
struct GrowthRule {
  double mdl_factor = 1.0;
  double min_leaf_occupancy = 0.0;
  std::string leaf_stem;
};

class TreeGrower {
 public:
  TreeGrower(int position, const std::vector<Item>& items, const std::vector<PhoneQuestion>& questions,
             const Eigen::VectorXd& floor, const GrowthRule& options)
      : items_(items), questions_(questions), floor_(floor), options_(options) {
    result_.tree.state_position = position;
    answers_.assign(questions.size(), std::vector<uint8_t>(items.size(), 0));
    for (size_t q = 0; q < questions.size(); ++q) {
      for (size_t i = 0; i < items.size(); ++i) answers_[q][i] = questions[q].Matches(items[i].context) ? 1 : 0;
    }
  }

  GrownTree Grow() {
    const int64_t size = floor_.size();
    StateAccumulator root = ZeroAccumulator(size);
    std::vector<int> all;
    for (size_t i = 0; i < items_.size(); ++i) {
      all.push_back(static_cast<int>(i));
      AddTo(*items_[i].stats, &root);
      result_.summary.log_likelihood_untied += NodeLogLikelihood(*items_[i].stats, floor_);
    }
    result_.summary.num_contexts = static_cast<int>(items_.size());
    result_.summary.occupancy = root.occupancy;
    // K = 2D parameters per added leaf (Shinoda & Watanabe 2000, eq. 14).
    threshold_ = options_.mdl_factor * 0.5 * (2.0 * static_cast<double>(size)) * std::log(root.occupancy);
    result_.summary.mdl_threshold = threshold_;
    result_.summary.log_likelihood_root = NodeLogLikelihood(root, floor_);
    GrowNode(all, root);
    result_.summary.num_leaves = static_cast<int>(result_.leaves.size());
    return std::move(result_);
  }

 private:
  // Appends the subtree of the items (whose pooled statistics are pooled)
  // in preorder, the "no" subtree before the "yes" one; returns its index.
  int GrowNode(const std::vector<int>& node_items, const StateAccumulator& pooled) {
    const int index = static_cast<int>(result_.tree.nodes.size());
    result_.tree.nodes.emplace_back();
    const double parent = NodeLogLikelihood(pooled, floor_);
    const int64_t size = floor_.size();
    int best = -1;
    double best_gain = 0;
    StateAccumulator best_yes, best_no;
    StateAccumulator yes = ZeroAccumulator(size);
    StateAccumulator no = ZeroAccumulator(size);
    for (size_t q = 0; q < questions_.size(); ++q) {
      yes.occupancy = no.occupancy = 0;
      yes.sum.setZero();
      yes.sum_squares.setZero();
      no.sum.setZero();
      no.sum_squares.setZero();
      int num_yes = 0;
      for (const int i : node_items) {
        if (answers_[q][static_cast<size_t>(i)] != 0) {
          AddTo(*items_[static_cast<size_t>(i)].stats, &yes);
          ++num_yes;
        } else {
          AddTo(*items_[static_cast<size_t>(i)].stats, &no);
        }
      }
      if (num_yes == 0 || num_yes == static_cast<int>(node_items.size())) continue;
      if (yes.occupancy < options_.min_leaf_occupancy || no.occupancy < options_.min_leaf_occupancy) continue;
      const double gain = NodeLogLikelihood(yes, floor_) + NodeLogLikelihood(no, floor_) - parent;
      if (gain > best_gain) {
        best = static_cast<int>(q);
        best_gain = gain;
        best_yes = yes;
        best_no = no;
      }
    }
    if (best < 0 || best_gain < threshold_) {
      DecisionTreeNode& leaf = result_.tree.nodes[static_cast<size_t>(index)];
      leaf.leaf = StrCat(options_.leaf_stem, "_", result_.leaves.size() + 1);
      result_.leaves.push_back(NodeGaussian(pooled, floor_));
      result_.summary.log_likelihood_tied += parent;
      return index;
    }
    std::vector<int> yes_items, no_items;
    for (const int i : node_items) {
      (answers_[static_cast<size_t>(best)][static_cast<size_t>(i)] != 0 ? yes_items : no_items).push_back(i);
    }
    const int no_child = GrowNode(no_items, best_no);
    const int yes_child = GrowNode(yes_items, best_yes);
    DecisionTreeNode& node = result_.tree.nodes[static_cast<size_t>(index)];
    node.question = best;
    node.no = no_child;
    node.yes = yes_child;
    return index;
  }

  const std::vector<Item>& items_;
  const std::vector<PhoneQuestion>& questions_;
  const Eigen::VectorXd& floor_;
  const GrowthRule& options_;
  std::vector<std::vector<uint8_t>> answers_;  // [question][item]
  double threshold_ = 0;
  GrownTree result_;
};

// The leaf of tree reached by context.
const std::string& FindLeaf(const DecisionTree& tree, const std::vector<PhoneQuestion>& questions,
                            const TriphoneContext& context) {
  int n = 0;
  while (!tree.nodes[static_cast<size_t>(n)].is_leaf()) {
    const DecisionTreeNode& node = tree.nodes[static_cast<size_t>(n)];
    n = questions[static_cast<size_t>(node.question)].Matches(context) ? node.yes : node.no;
  }
  return tree.nodes[static_cast<size_t>(n)].leaf;
}

// The message part for names with unknown phones (name -> its unknown
// phones): the distinct phones, then the names (the first 10).
std::string ListUnknown(const std::vector<std::pair<std::string, std::vector<std::string>>>& unknown) {
  std::vector<std::string> phones;
  std::set<std::string> seen;
  std::vector<std::string> names;
  for (const auto& [name, missing] : unknown) {
    for (const std::string& p : missing) {
      if (seen.insert(p).second) phones.push_back(Quote(p));
    }
    if (names.size() < 10) names.push_back(Quote(name));
  }
  if (unknown.size() > names.size()) names.push_back(StrCat("... (", unknown.size() - names.size(), " more)"));
  return StrCat("phone(s) not in the phone set: ", Join(phones, ", "), "; in ", unknown.size(),
                " triphone(s): ", Join(names, ", "));
}

// The context of a triphone name whose phones the trees know; errors start
// with `what`.
TriphoneContext KnownContext(const StateTyingTrees& trees, const std::string& triphone, const char* what) {
  TriphoneContext context;
  if (!ParseTriphone(triphone, &context)) {
    throw Error(StrCat(what, ": ", Quote(triphone), " is not a triphone name \"l-c+r\""));
  }
  const std::vector<std::string> unknown = UnknownPhones(triphone, trees.Phones());
  if (!unknown.empty()) throw Error(StrCat(what, ": ", ListUnknown({{triphone, unknown}})));
  return context;
}

// The structure checks of StateTyingTrees::Check() for one tree; its leaf
// names join *leaves (which must not have them yet).
void CheckTree(const DecisionTree& tree, const std::string& where, size_t num_questions,
               std::set<std::string>* leaves) {
  if (tree.nodes.empty()) throw Error(where + ": no node");
  std::vector<int> parents(tree.nodes.size(), 0);
  for (size_t n = 0; n < tree.nodes.size(); ++n) {
    const DecisionTreeNode& node = tree.nodes[n];
    if (node.is_leaf()) {
      if (node.leaf.empty()) throw Error(StrCat(where, ": leaf node ", n, " has no name"));
      if (!leaves->insert(node.leaf).second) throw Error(StrCat(where, ": leaf ", Quote(node.leaf), " is used twice"));
      continue;
    }
    if (node.question >= static_cast<int>(num_questions)) {
      throw Error(StrCat(where, ": node ", n, " asks question ", node.question, " of ", num_questions));
    }
    for (const int child : {node.no, node.yes}) {
      if (child <= static_cast<int>(n) || child >= static_cast<int>(tree.nodes.size())) {
        throw Error(StrCat(where, ": node ", n, " has child ", child, ", expected a node in (", n, ", ",
                           tree.nodes.size(), ")"));
      }
      if (++parents[static_cast<size_t>(child)] > 1) {
        throw Error(StrCat(where, ": node ", child, " has two parents"));
      }
    }
  }
  for (size_t n = 1; n < tree.nodes.size(); ++n) {
    if (parents[n] == 0) throw Error(StrCat(where, ": node ", n, " has no parent"));
  }
}

}  // namespace

int DecisionTree::NumLeaves() const {
  int n = 0;
  for (const DecisionTreeNode& node : nodes) n += node.is_leaf() ? 1 : 0;
  return n;
}

std::set<std::string> StateTyingTrees::Phones() const { return QuestionPhones(questions); }

std::vector<std::string> StateTyingTrees::LeafNames(const std::string& triphone) const {
  const TriphoneContext context = KnownContext(*this, triphone, "state tying trees");
  std::vector<std::string> leaves;
  for (const DecisionTree& tree : trees) leaves.push_back(FindLeaf(tree, questions, context));
  return leaves;
}

void StateTyingTrees::Check() const {
  if (trees.empty()) throw Error("state tying trees: no tree");
  std::set<std::string> leaves;
  for (size_t t = 0; t < trees.size(); ++t) {
    const DecisionTree& tree = trees[t];
    if (tree.state_position != static_cast<int>(t)) {
      throw Error(StrCat("state tying trees: tree ", t + 1, " is for state ", tree.state_position + 2,
                         ", expected state ", t + 2, " (one tree per state, in order)"));
    }
    CheckTree(tree, StrCat("state tying trees: tree of state ", t + 2), questions.size(), &leaves);
  }
  if (!has_duration_tree()) {
    if (!duration_leaves.empty()) throw Error("state tying trees: duration leaves without a duration tree");
    return;
  }
  std::set<std::string> duration_leaf_names;
  CheckTree(duration_tree, "state tying trees: duration tree", questions.size(), &duration_leaf_names);
  for (const std::string& leaf : duration_leaf_names) {
    if (leaves.count(leaf) != 0) {
      throw Error(StrCat("state tying trees: duration leaf ", Quote(leaf), " is also a state tree's leaf"));
    }
    const auto it = duration_leaves.find(leaf);
    if (it == duration_leaves.end()) {
      throw Error(StrCat("state tying trees: duration leaf ", Quote(leaf), " has no duration model"));
    }
    if (it->second.size() != trees.size()) {
      throw Error(StrCat("state tying trees: duration leaf ", Quote(leaf), " has ", it->second.size(),
                         " state durations, expected ", trees.size()));
    }
  }
  if (duration_leaves.size() != duration_leaf_names.size()) {
    throw Error("state tying trees: duration models of leaves the duration tree does not have");
  }
}

std::string StateTyingTrees::DurationLeafName(const std::string& triphone) const {
  FACEWORK_CHECK(has_duration_tree());
  return FindLeaf(duration_tree, questions, KnownContext(*this, triphone, "duration tree"));
}

void StateTyingTrees::RestoreDurationLeaves(const HmmModelSet& set) {
  if (!has_duration_tree()) return;
  std::map<std::string, std::vector<DurationGaussian>> restored;
  std::map<std::string, std::string> source;  // leaf -> the triphone its durations came from
  for (const HmmModelSet::Model& m : set.models) {
    TriphoneContext context;
    if (m.durations.empty() || !ParseTriphone(m.name, &context)) continue;
    const std::string leaf = DurationLeafName(m.name);
    const auto [it, inserted] = restored.emplace(leaf, m.durations);
    if (inserted) {
      source[leaf] = m.name;
    } else if (it->second != m.durations) {
      throw Error(StrCat("duration tree: triphones ", Quote(source[leaf]), " and ", Quote(m.name),
                         " reach leaf ", Quote(leaf), " but have different durations (not tied by this tree?)"));
    }
  }
  std::set<std::string> names;
  CheckTree(duration_tree, "duration tree", questions.size(), &names);
  for (const std::string& leaf : names) {
    if (restored.count(leaf) == 0) {
      throw Error(StrCat("duration tree: no triphone of the model set reaches leaf ", Quote(leaf),
                         ", so its durations are unknown"));
    }
  }
  duration_leaves = std::move(restored);
}

void StateTyingOptions::Check() const {
  if (!(mdl_factor > 0.0 && std::isfinite(mdl_factor))) {
    throw Error(StrCat("state tying options: mdl_factor must be finite and > 0, got ", mdl_factor));
  }
  if (!(min_leaf_occupancy >= 0.0 && std::isfinite(min_leaf_occupancy))) {
    throw Error(StrCat("state tying options: min_leaf_occupancy must be finite and >= 0, got ", min_leaf_occupancy));
  }
  if (!(variance_floor_fraction >= 0.0 && variance_floor_fraction < 1.0)) {
    throw Error(
        StrCat("state tying options: variance_floor_fraction must be in [0, 1), got ", variance_floor_fraction));
  }
}

StateTyingTrees TieTriphoneStates(const HmmStatistics& stats, const std::vector<PhoneQuestion>& questions,
                                  const StateTyingOptions& options, HmmModelSet* set, StateTyingSummary* summary) {
  FACEWORK_CHECK(set != nullptr);
  const auto start = std::chrono::steady_clock::now();
  options.Check();
  set->Check();
  if (questions.empty()) throw Error("state tying: no question");
  const std::set<std::string> phones = QuestionPhones(questions);

  // The triphones, their contexts, and the checks of the header.
  std::vector<int> triphones;
  std::vector<TriphoneContext> contexts(set->models.size());
  std::vector<std::pair<std::string, std::vector<std::string>>> unknown;
  std::vector<int> uses(set->states.size(), 0);
  for (const HmmModelSet::Model& m : set->models) {
    for (const int id : m.state_ids) ++uses[static_cast<size_t>(id)];
  }
  int num_states = -1;
  for (size_t m = 0; m < set->models.size(); ++m) {
    const HmmModelSet::Model& model = set->models[m];
    if (!ParseTriphone(model.name, &contexts[m])) continue;
    const std::vector<std::string> missing = UnknownPhones(model.name, phones);
    if (!missing.empty()) unknown.emplace_back(model.name, missing);
    if (num_states < 0) num_states = model.num_states();
    if (model.num_states() != num_states) {
      throw Error(StrCat("state tying: triphone ", Quote(model.name), " has ", model.num_states(),
                         " states, expected ", num_states, " as the first triphone"));
    }
    for (const int id : model.state_ids) {
      if (uses[static_cast<size_t>(id)] != 1) {
        throw Error(StrCat("state tying: state ", id, " of triphone ", Quote(model.name), " is used ",
                           uses[static_cast<size_t>(id)], " times; expected untied triphone states"));
      }
    }
    triphones.push_back(static_cast<int>(m));
  }
  if (triphones.empty()) throw Error("state tying: the model set has no triphone \"l-c+r\"");
  if (!unknown.empty()) {
    throw Error(StrCat("state tying: ", ListUnknown(unknown)));
  }

  // Items per position, and the floor from all of them pooled.
  const int64_t size = set->vector_size;
  std::vector<std::vector<Item>> items(static_cast<size_t>(num_states));
  StateAccumulator global = ZeroAccumulator(size);
  for (const int m : triphones) {
    const HmmModelSet::Model& model = set->models[static_cast<size_t>(m)];
    for (int j = 0; j < num_states; ++j) {
      const auto it = stats.states.find(model.state_ids[static_cast<size_t>(j)]);
      if (it == stats.states.end() || !(it->second.occupancy > 0.0)) continue;
      FACEWORK_CHECK_EQ(it->second.sum.size(), size);
      items[static_cast<size_t>(j)].push_back(Item{contexts[static_cast<size_t>(m)], &it->second});
      AddTo(it->second, &global);
    }
  }
  for (int j = 0; j < num_states; ++j) {
    if (items[static_cast<size_t>(j)].empty()) {
      throw Error(StrCat("state tying: no triphone has statistics for state ", j + 2,
                         " (statistics of another model set?)"));
    }
  }
  const Eigen::VectorXd global_variance =
      global.sum_squares / global.occupancy - (global.sum / global.occupancy).cwiseAbs2();
  const Eigen::VectorXd floor = (options.variance_floor_fraction * global_variance).cwiseMax(kMinVariance);

  std::vector<GrownTree> grown(static_cast<size_t>(num_states));
  ParallelFor(0, num_states, options.num_threads, [&](int64_t j) {
    const GrowthRule rule{options.mdl_factor, options.min_leaf_occupancy,
                          StrCat(options.leaf_name_prefix, "s", j + 2)};
    grown[static_cast<size_t>(j)] =
        TreeGrower(static_cast<int>(j), items[static_cast<size_t>(j)], questions, floor, rule).Grow();
  });

  StateTyingTrees trees;
  trees.questions = questions;
  for (const GrownTree& g : grown) trees.trees.push_back(g.tree);
  trees.Check();

  // The new pool: the leaves tree by tree, then the other models' states.
  HmmModelSet result = *set;
  result.states.clear();
  result.state_names.clear();
  std::vector<int> new_id(set->states.size(), -1);
  std::vector<uint8_t> is_triphone(set->models.size(), 0);
  for (const int m : triphones) is_triphone[static_cast<size_t>(m)] = 1;
  std::map<std::string, int> leaf_ids;
  for (const GrownTree& g : grown) {
    int k = 0;
    for (const DecisionTreeNode& node : g.tree.nodes) {
      if (!node.is_leaf()) continue;
      leaf_ids[node.leaf] = static_cast<int>(result.states.size());
      result.states.push_back(g.leaves[static_cast<size_t>(k++)]);
      result.state_names.push_back(node.leaf);
    }
  }
  for (size_t m = 0; m < set->models.size(); ++m) {
    if (is_triphone[m] != 0) continue;
    for (const int id : set->models[m].state_ids) {
      if (new_id[static_cast<size_t>(id)] >= 0) continue;
      new_id[static_cast<size_t>(id)] = static_cast<int>(result.states.size());
      result.states.push_back(set->states[static_cast<size_t>(id)]);
      result.state_names.push_back(set->state_names.empty() ? "" : set->state_names[static_cast<size_t>(id)]);
    }
  }
  for (size_t m = 0; m < result.models.size(); ++m) {
    HmmModelSet::Model& model = result.models[m];
    if (is_triphone[m] == 0) {
      for (int& id : model.state_ids) id = new_id[static_cast<size_t>(id)];
      continue;
    }
    for (int j = 0; j < num_states; ++j) {
      model.state_ids[static_cast<size_t>(j)] =
          leaf_ids.at(FindLeaf(trees.trees[static_cast<size_t>(j)], questions, contexts[m]));
    }
  }
  // Renumber the pool in order of first use by the models, the order in
  // which the MMF reader rebuilds it, so that a written set reads back equal.
  {
    std::vector<int> order(result.states.size(), -1);
    std::vector<DiagonalGaussian> states;
    std::vector<std::string> names;
    for (HmmModelSet::Model& model : result.models) {
      for (int& id : model.state_ids) {
        if (order[static_cast<size_t>(id)] < 0) {
          order[static_cast<size_t>(id)] = static_cast<int>(states.size());
          states.push_back(std::move(result.states[static_cast<size_t>(id)]));
          names.push_back(std::move(result.state_names[static_cast<size_t>(id)]));
        }
        id = order[static_cast<size_t>(id)];
      }
    }
    result.states = std::move(states);
    result.state_names = std::move(names);
  }
  result.Check();
  *set = std::move(result);
  if (summary != nullptr) {
    *summary = StateTyingSummary();
    for (const GrownTree& g : grown) {
      summary->trees.push_back(g.summary);
      summary->num_tied_states += g.summary.num_leaves;
    }
    summary->seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  }
  return trees;
}

void DurationTyingOptions::Check() const {
  if (!(mdl_factor > 0.0 && std::isfinite(mdl_factor))) {
    throw Error(StrCat("duration tying options: mdl_factor must be finite and > 0, got ", mdl_factor));
  }
  if (!(min_leaf_occurrences >= 0.0 && std::isfinite(min_leaf_occurrences))) {
    throw Error(
        StrCat("duration tying options: min_leaf_occurrences must be finite and >= 0, got ", min_leaf_occurrences));
  }
  if (!(variance_floor > 0.0 && std::isfinite(variance_floor))) {
    throw Error(StrCat("duration tying options: variance_floor must be finite and > 0, got ", variance_floor));
  }
}

void TieTriphoneDurations(const HmmStatistics& stats, const DurationTyingOptions& options, HmmModelSet* set,
                          StateTyingTrees* trees, DurationTyingSummary* summary) {
  FACEWORK_CHECK(set != nullptr && trees != nullptr);
  options.Check();
  trees->Check();
  const int num_states = trees->num_states();
  // One context per triphone with duration statistics: its occurrences as
  // the occupancy, its state durations as a vector of N.
  std::vector<std::pair<size_t, TriphoneContext>> triphones;  // model index, context
  std::vector<StateAccumulator> accumulators;
  accumulators.reserve(set->models.size());
  std::vector<Item> items;
  for (size_t m = 0; m < set->models.size(); ++m) {
    const HmmModelSet::Model& model = set->models[m];
    TriphoneContext context;
    if (!ParseTriphone(model.name, &context)) continue;
    triphones.emplace_back(m, context);
    if (model.num_states() != num_states) {
      throw Error(StrCat("duration tying: triphone ", Quote(model.name), " has ", model.num_states(),
                         " states, the trees ", num_states));
    }
    const std::vector<std::string> missing = UnknownPhones(model.name, trees->Phones());
    if (!missing.empty()) throw Error(StrCat("duration tying: ", ListUnknown({{model.name, missing}})));
    const auto it = stats.durations.find(static_cast<int>(m));
    if (it == stats.durations.end() || !(it->second.count > 0.0)) continue;
    FACEWORK_CHECK_EQ(it->second.sum.size(), num_states);
    StateAccumulator a;
    a.occupancy = it->second.count;
    a.sum = it->second.sum;
    a.sum_squares = it->second.sum_squares;
    accumulators.push_back(std::move(a));
    items.push_back(Item{context, &accumulators.back()});
  }
  if (items.empty()) throw Error("duration tying: no triphone has duration statistics");
  const Eigen::VectorXd floor = Eigen::VectorXd::Constant(num_states, options.variance_floor);
  const GrowthRule rule{options.mdl_factor, options.min_leaf_occurrences, StrCat(options.leaf_name_prefix, "dur_s2")};
  GrownTree grown = TreeGrower(0, items, trees->questions, floor, rule).Grow();
  std::map<std::string, std::vector<DurationGaussian>> leaves;
  size_t k = 0;
  for (const DecisionTreeNode& node : grown.tree.nodes) {
    if (!node.is_leaf()) continue;
    const DiagonalGaussian& g = grown.leaves[k++];
    std::vector<DurationGaussian> durations(static_cast<size_t>(num_states));
    for (int j = 0; j < num_states; ++j) durations[static_cast<size_t>(j)] = {g.mean[j], g.variance[j]};
    leaves[node.leaf] = std::move(durations);
  }
  StateTyingTrees result = *trees;
  result.duration_tree = std::move(grown.tree);
  result.duration_leaves = std::move(leaves);
  result.Check();
  for (const auto& [m, context] : triphones) {
    set->models[m].durations = result.duration_leaves.at(FindLeaf(result.duration_tree, result.questions, context));
  }
  *trees = std::move(result);
  if (summary != nullptr) {
    summary->num_contexts = grown.summary.num_contexts;
    summary->num_leaves = grown.summary.num_leaves;
    summary->occurrences = grown.summary.occupancy;
  }
}

int AddTriphoneModels(const StateTyingTrees& trees, const std::vector<std::string>& triphones, HmmModelSet* set) {
  FACEWORK_CHECK(set != nullptr);
  trees.Check();
  const std::set<std::string> phones = trees.Phones();
  std::set<std::string> present;
  for (const HmmModelSet::Model& m : set->models) present.insert(m.name);
  std::vector<std::string> wanted;
  std::vector<std::pair<std::string, std::vector<std::string>>> unknown;
  std::vector<std::string> not_triphones;
  for (const std::string& name : triphones) {
    if (present.count(name) != 0) continue;
    present.insert(name);
    TriphoneContext context;
    if (!ParseTriphone(name, &context)) {
      not_triphones.push_back(Quote(name));
      continue;
    }
    const std::vector<std::string> missing = UnknownPhones(name, phones);
    if (!missing.empty()) {
      unknown.emplace_back(name, missing);
    } else {
      wanted.push_back(name);
    }
  }
  if (!not_triphones.empty()) {
    throw Error(StrCat("triphone lookup: ", not_triphones.size(), " name(s) are not triphones \"l-c+r\": ",
                       Join(not_triphones, ", ")));
  }
  if (!unknown.empty()) throw Error(StrCat("triphone lookup: ", ListUnknown(unknown)));
  std::map<std::string, int> state_ids;
  for (size_t s = 0; s < set->state_names.size(); ++s) {
    if (!set->state_names[s].empty()) state_ids[set->state_names[s]] = static_cast<int>(s);
  }
  std::vector<HmmModelSet::Model> added;
  for (const std::string& name : wanted) {
    TriphoneContext context;
    ParseTriphone(name, &context);
    const HmmModelSet::Model* phone = set->Find(context.centre);
    if (phone == nullptr) {
      throw Error(StrCat("triphone lookup: ", Quote(name), ": the model set has no model of its central phone ",
                         Quote(context.centre), " to take the transitions and durations from"));
    }
    if (phone->num_states() != trees.num_states()) {
      throw Error(StrCat("triphone lookup: ", Quote(name), ": the model of ", Quote(context.centre), " has ",
                         phone->num_states(), " states, the trees ", trees.num_states()));
    }
    HmmModelSet::Model m;
    m.name = name;
    for (const std::string& leaf : trees.LeafNames(name)) {
      const auto it = state_ids.find(leaf);
      if (it == state_ids.end()) {
        throw Error(StrCat("triphone lookup: ", Quote(name), ": tree leaf ", Quote(leaf),
                           " has no state of that name in the model set"));
      }
      m.state_ids.push_back(it->second);
    }
    m.transition_id = phone->transition_id;
    m.durations = trees.has_duration_tree() ? trees.duration_leaves.at(trees.DurationLeafName(name)) : phone->durations;
    added.push_back(std::move(m));
  }
  for (HmmModelSet::Model& m : added) set->models.push_back(std::move(m));
  return static_cast<int>(added.size());
}

int FindOrAddTriphoneModel(const StateTyingTrees& trees, const std::string& name, HmmModelSet* set) {
  FACEWORK_CHECK(set != nullptr);
  const int index = set->FindIndex(name);
  if (index >= 0) return index;
  AddTriphoneModels(trees, {name}, set);
  return static_cast<int>(set->models.size()) - 1;
}

}  // namespace facework
