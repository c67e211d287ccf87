#include "hmm/decision_tree.h"

#include <gtest/gtest.h>

#include <cmath>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/random.h"
#include "hmm/decision_tree_io.h"
#include "hmm/hmm_training.h"
#include "hmm/htk_mmf_io.h"
#include "hmm/phone_questions.h"
#include "hmm/training_data.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

// A small phone set: two vowels, three stops, silence.
PhoneClassMap Classes() {
  return {{"_", "silence"}, {"a", "vowel"}, {"i", "vowel"}, {"p", "stop"}, {"t", "stop"}, {"k", "stop"}};
}

const std::vector<std::string> kPhones = {"_", "a", "i", "p", "t", "k"};

// Monophones of kPhones with 3 states over vector_size 2, and every triphone
// l-c+r (l, r in kPhones or the edge "x") cloned from them.
HmmModelSet Triphones(std::vector<std::string>* names) {
  HmmModelSet mono;
  mono.vector_size = 2;
  mono.stream_widths = {2};
  for (const std::string& p : kPhones) {
    HmmModelSet::Model m;
    m.name = p;
    for (int j = 0; j < 3; ++j) {
      m.state_ids.push_back(static_cast<int>(mono.states.size()));
      mono.states.push_back(DiagonalGaussian{Eigen::Vector2d(0, 0), Eigen::Vector2d(1, 1)});
    }
    m.transition_id = static_cast<int>(mono.transitions.size());
    mono.transitions.push_back(LeftToRightTransitions(3, 0.6));
    m.durations.assign(3, DurationGaussian{3.0, 1.0});
    mono.models.push_back(m);
  }
  std::vector<std::string> contexts = kPhones;
  contexts.push_back("x");
  for (const std::string& l : contexts) {
    for (const std::string& c : kPhones) {
      for (const std::string& r : contexts) names->push_back(l + "-" + c + "+" + r);
    }
  }
  return CloneTriphones(mono, *names);
}

// Statistics of frames_per_state frames drawn from N(μ, 1) per dimension for
// every state of the triphones of set, with μ = (3, 0)
// when the right phone is a stop and (0, 0) otherwise: the only context that
// matters is the class of the right phone.
HmmStatistics RightStopStatistics(const HmmModelSet& set, int frames_per_state, uint64_t seed) {
  Rng rng(seed);
  HmmStatistics stats;
  for (const HmmModelSet::Model& m : set.models) {
    TriphoneContext context;
    if (!ParseTriphone(m.name, &context)) continue;
    const bool stop = context.right == "p" || context.right == "t" || context.right == "k";
    for (const int id : m.state_ids) {
      StateAccumulator& a = stats.State(id, 2);
      for (int f = 0; f < frames_per_state; ++f) {
        const Eigen::Vector2d o(rng.Normal(stop ? 3.0 : 0.0, 1.0), rng.Normal(0.0, 1.0));
        a.occupancy += 1;
        a.sum += o;
        a.sum_squares += o.cwiseAbs2();
      }
    }
  }
  return stats;
}

TEST(PhoneQuestions, ClassesPhonesAndEdges) {
  const std::vector<PhoneQuestion> q = MakePhoneQuestions(Classes(), {{"sound", {"vowel", "stop"}}});
  // Per position: 3 classes + 1 union + 6 phones, and the edge for L and R.
  ASSERT_EQ(q.size(), 3u * 10u + 2u);
  EXPECT_EQ(q.front().name, "L-silence");
  EXPECT_EQ(q[1].name, "L-stop");
  EXPECT_EQ(q[1].phones, (std::set<std::string>{"k", "p", "t"}));
  EXPECT_EQ(q[3].name, "L-sound");
  EXPECT_EQ(q[3].phones.size(), 5u);
  EXPECT_EQ(q[10].name, "L-x");
  EXPECT_EQ(q[11].name, "C-silence");
  EXPECT_EQ(q.back().name, "R-x");
  EXPECT_EQ(QuestionPhones(q), (std::set<std::string>{"_", "a", "i", "k", "p", "t"}));
  TriphoneContext c;
  ASSERT_TRUE(ParseTriphone("x-a+p", &c));
  EXPECT_EQ(q[22].name, "R-stop");
  EXPECT_TRUE(q[22].Matches(c));
  EXPECT_FALSE(q[1].Matches(c));       // L-stop
  EXPECT_TRUE(q[10].Matches(c));       // L-x
  EXPECT_FALSE(ParseTriphone("a", &c));
  EXPECT_FALSE(ParseTriphone("a+b", &c));
  ASSERT_TRUE(ParseTriphone("e~-9~+@", &c));
  EXPECT_EQ(c.centre, "9~");
}

TEST(PhoneQuestions, InvalidInput) {
  EXPECT_ERROR_CONTAINS(MakePhoneQuestions(Classes(), {{"vowels", {"vowl"}}}),
                        "union \"vowels\": class \"vowl\" is not a class of the phone set (its classes: silence, "
                        "stop, vowel)");
  EXPECT_ERROR_CONTAINS(MakePhoneQuestions(Classes(), {{"stop", {"vowel"}}}), "two questions are named \"L-stop\"");
  EXPECT_ERROR_CONTAINS(MakePhoneQuestions({}), "the phone set is empty");
  EXPECT_ERROR_CONTAINS(MakePhoneQuestions({{"x", "other"}}), "has a phone \"x\"");
}

// The right-stop case: each tree splits on R-stop once and stops there (the
// other 40-odd questions only fit noise, which MDL refuses).
TEST(DecisionTree, FindsTheSharedClassAndStopsByMdl) {
  std::vector<std::string> names;
  HmmModelSet set = Triphones(&names);
  const HmmStatistics stats = RightStopStatistics(set, 40, 7);
  const size_t num_untied = set.states.size();
  StateTyingSummary summary;
  const StateTyingTrees trees = TieTriphoneStates(stats, MakePhoneQuestions(Classes()), {}, &set, &summary);
  ASSERT_EQ(trees.num_states(), 3);
  for (const DecisionTree& tree : trees.trees) {
    ASSERT_EQ(tree.nodes.size(), 3u) << FormatStateTyingTrees(trees);
    EXPECT_EQ(trees.questions[static_cast<size_t>(tree.nodes[0].question)].name, "R-stop");
  }
  EXPECT_EQ(summary.num_tied_states, 6);
  // 6 phone models x 3 states + 6 leaves remain in the pool.
  EXPECT_EQ(set.states.size(), 6u * 3u + 6u);
  EXPECT_LT(set.states.size(), num_untied);
  // The leaves are the pooled ML Gaussians: means near (3, 0) and (0, 0).
  const HmmModelSet::Model* stop = set.Find("a-i+t");
  const HmmModelSet::Model* other = set.Find("p-_+x");
  ASSERT_NE(stop, nullptr);
  ASSERT_NE(other, nullptr);
  for (int j = 0; j < 3; ++j) {
    const DiagonalGaussian& s = set.states[static_cast<size_t>(stop->state_ids[static_cast<size_t>(j)])];
    const DiagonalGaussian& o = set.states[static_cast<size_t>(other->state_ids[static_cast<size_t>(j)])];
    EXPECT_NEAR(s.mean[0], 3.0, 0.05);
    EXPECT_NEAR(o.mean[0], 0.0, 0.05);
    EXPECT_NEAR(s.variance[0], 1.0, 0.05);
    EXPECT_EQ(set.state_names[static_cast<size_t>(stop->state_ids[static_cast<size_t>(j)])],
              StrCat("s", j + 2, "_2"));  // the "yes" leaf comes second
  }
  // Every triphone with a stop on the right shares the states of "a-i+t".
  for (const std::string& name : names) {
    const bool right_stop = name.back() == 'p' || name.back() == 't' || name.back() == 'k';
    EXPECT_EQ(set.Find(name)->state_ids, (right_stop ? stop : other)->state_ids) << name;
  }
  // Gains: tying loses likelihood against untied states, gains over one root.
  for (const StateTyingSummary::Tree& t : summary.trees) {
    EXPECT_EQ(t.num_contexts, static_cast<int>(names.size()));
    EXPECT_NEAR(t.mdl_threshold, 2.0 * std::log(t.occupancy), 1e-9);  // K/2 log Γ with K = 2 D = 4
    EXPECT_LT(t.log_likelihood_tied, t.log_likelihood_untied);
    EXPECT_GT(t.log_likelihood_tied - t.log_likelihood_root, t.mdl_threshold);
  }
  // The MMF writer gets one ~s macro per leaf, and the set reads back.
  const std::filesystem::path mmf = TestDir("hmm") / "tied.mmf";
  WriteHtkMmf(set, mmf);
  HmmModelSet without_durations = set;  // they go to a separate MMF
  for (HmmModelSet::Model& m : without_durations.models) m.durations.clear();
  const HmmModelSet read = ReadHtkMmf(mmf);
  EXPECT_TRUE(read == without_durations);
  EXPECT_EQ(std::count_if(set.state_names.begin(), set.state_names.end(),
                          [](const std::string& n) { return !n.empty(); }),
            6);
}

TEST(DecisionTree, SmallMdlFactorSplitsOnNoise) {
  std::vector<std::string> names;
  HmmModelSet set = Triphones(&names);
  const HmmStatistics stats = RightStopStatistics(set, 40, 7);
  StateTyingOptions options;
  options.mdl_factor = 0.01;
  StateTyingSummary summary;
  TieTriphoneStates(stats, MakePhoneQuestions(Classes()), options, &set, &summary);
  EXPECT_GT(summary.num_tied_states, 30);
}

// With a small MDL factor the trees would split much further; the leaf
// occupancy floor then decides where they stop.
TEST(DecisionTree, LeafOccupancyFloor) {
  std::vector<std::string> names;
  HmmModelSet untied = Triphones(&names);
  const HmmStatistics stats = RightStopStatistics(untied, 40, 7);
  for (const double floor : {500.0, 2000.0, 5000.0}) {
    HmmModelSet set = untied;
    StateTyingOptions options;
    options.mdl_factor = 0.01;
    options.min_leaf_occupancy = floor;
    const StateTyingTrees trees = TieTriphoneStates(stats, MakePhoneQuestions(Classes()), options, &set);
    std::map<std::string, double> occupancy;
    for (const std::string& name : names) {
      const std::vector<std::string> leaves = trees.LeafNames(name);
      const HmmModelSet::Model* m = untied.Find(name);
      for (int j = 0; j < 3; ++j) {
        occupancy[leaves[static_cast<size_t>(j)]] += stats.states.at(m->state_ids[static_cast<size_t>(j)]).occupancy;
      }
    }
    for (const auto& [leaf, occ] : occupancy) EXPECT_GE(occ, floor) << leaf;
    if (floor == 5000.0) {
      // 294 triphones x 40 frames = 11 760 per tree; the stop half has
      // 126 x 40 = 5 040 frames, so R-stop is still allowed and nothing below.
      for (const DecisionTree& tree : trees.trees) EXPECT_EQ(tree.NumLeaves(), 2);
    }
  }
  HmmModelSet set = untied;
  StateTyingOptions options;
  options.min_leaf_occupancy = 6000;
  const StateTyingTrees trees = TieTriphoneStates(stats, MakePhoneQuestions(Classes()), options, &set);
  for (const DecisionTree& tree : trees.trees) EXPECT_EQ(tree.NumLeaves(), 1);
}

TEST(DecisionTree, UnseenTriphones) {
  std::vector<std::string> names;
  HmmModelSet full = Triphones(&names);
  // Train without any triphone of central phone "k" or right context "t".
  std::vector<std::string> seen;
  for (const std::string& n : names) {
    if (n.find("-k+") == std::string::npos && n.back() != 't') seen.push_back(n);
  }
  HmmModelSet phones = full;
  phones.models.resize(kPhones.size());  // the phones come first
  HmmModelSet set = CloneTriphones(phones, seen);
  const HmmStatistics set_stats = RightStopStatistics(set, 40, 3);
  const StateTyingTrees trees = TieTriphoneStates(set_stats, MakePhoneQuestions(Classes()), {}, &set);
  ASSERT_EQ(set.FindIndex("a-k+t"), -1);
  const size_t before = set.models.size();
  EXPECT_EQ(AddTriphoneModels(trees, {"a-k+t", "x-k+a", "a-i+t", "a-k+t"}, &set), 3);
  EXPECT_EQ(set.models.size(), before + 3);
  set.Check();
  // An unseen right-stop context shares the states of the seen ones.
  EXPECT_EQ(set.Find("a-k+t")->state_ids, set.Find("i-a+p")->state_ids);
  EXPECT_EQ(set.Find("x-k+a")->state_ids, set.Find("i-a+_")->state_ids);
  EXPECT_EQ(set.Find("a-k+t")->transition_id, set.Find("k")->transition_id);
  EXPECT_EQ(set.Find("a-k+t")->durations.size(), 3u);
  // Lookup of a present model does not add it.
  EXPECT_EQ(FindOrAddTriphoneModel(trees, "a-k+t", &set), set.FindIndex("a-k+t"));
  const int added = FindOrAddTriphoneModel(trees, "t-t+t", &set);
  EXPECT_EQ(added, static_cast<int>(set.models.size()) - 1);
  EXPECT_EQ(set.models[static_cast<size_t>(added)].name, "t-t+t");
  // Unknown phones are listed, and nothing is added.
  const size_t now = set.models.size();
  EXPECT_ERROR_CONTAINS(AddTriphoneModels(trees, {"a-q+t", "zz-a+zz", "a-a+a"}, &set),
                        "triphone lookup: phone(s) not in the phone set: \"q\", \"zz\"; in 2 triphone(s): "
                        "\"a-q+t\", \"zz-a+zz\"");
  EXPECT_ERROR_CONTAINS(AddTriphoneModels(trees, {"a", "q", "a+b"}, &set),
                        "2 name(s) are not triphones \"l-c+r\": \"q\", \"a+b\"");
  EXPECT_EQ(set.models.size(), now);
  EXPECT_ERROR_CONTAINS(trees.LeafNames("x-a+y"), "phone(s) not in the phone set: \"y\"; in 1 triphone(s): \"x-a+y\"");
  EXPECT_ERROR_CONTAINS(trees.LeafNames("a"), "\"a\" is not a triphone name");
}

// Duration statistics: `occurrences` samples per triphone of state
// durations drawn from N(m, 1) frames per state, m = 8 when the left phone
// is a vowel and 3 otherwise (vowels lengthen what follows them).
HmmStatistics LeftVowelDurations(const HmmModelSet& set, int occurrences, uint64_t seed) {
  Rng rng(seed);
  HmmStatistics stats;
  for (size_t m = 0; m < set.models.size(); ++m) {
    TriphoneContext context;
    if (!ParseTriphone(set.models[m].name, &context)) continue;
    const double mean = context.left == "a" || context.left == "i" ? 8.0 : 3.0;
    DurationAccumulator& a = stats.Durations(static_cast<int>(m), 3);
    for (int k = 0; k < occurrences; ++k) {
      for (int j = 0; j < 3; ++j) {
        const double d = rng.Normal(mean, 1.0);
        a.sum[j] += d;
        a.sum_squares[j] += d * d;
      }
      a.count += 1;
    }
  }
  return stats;
}

TEST(DurationTying, FindsTheContextAndGivesUnseenTriphonesItsDurations) {
  std::vector<std::string> names;
  HmmModelSet full = Triphones(&names);
  // Seen: every triphone but those of central phone "k".
  std::vector<std::string> seen;
  for (const std::string& n : names) {
    if (n.find("-k+") == std::string::npos) seen.push_back(n);
  }
  HmmModelSet phones = full;
  phones.models.resize(kPhones.size());
  HmmModelSet set = CloneTriphones(phones, seen);
  StateTyingTrees trees = TieTriphoneStates(RightStopStatistics(set, 40, 7), MakePhoneQuestions(Classes()), {}, &set);
  const std::vector<DecisionTree> state_trees = trees.trees;
  DurationTyingSummary summary;
  TieTriphoneDurations(LeftVowelDurations(set, 5, 11), {}, &set, &trees, &summary);
  // One split, on the left vowel; the state trees untouched.
  ASSERT_TRUE(trees.has_duration_tree());
  ASSERT_EQ(trees.duration_tree.nodes.size(), 3u) << FormatDurationTree(trees);
  EXPECT_EQ(trees.questions[static_cast<size_t>(trees.duration_tree.nodes[0].question)].name, "L-vowel");
  EXPECT_EQ(trees.trees, state_trees);
  EXPECT_EQ(summary.num_leaves, 2);
  EXPECT_EQ(summary.num_contexts, static_cast<int>(seen.size()));
  EXPECT_EQ(summary.occurrences, 5.0 * static_cast<double>(seen.size()));
  EXPECT_EQ(trees.DurationLeafName("a-p+t"), "dur_s2_2");
  // Every seen triphone now has its leaf's durations, near the truth.
  for (const std::string& n : seen) {
    const std::vector<DurationGaussian>& d = set.Find(n)->durations;
    ASSERT_EQ(d.size(), 3u);
    const bool vowel = n[0] == 'a' || n[0] == 'i';
    EXPECT_NEAR(d[1].mean_frames, vowel ? 8.0 : 3.0, 0.15) << n;
    EXPECT_NEAR(d[1].variance_frames, 1.0, 0.2) << n;
    EXPECT_EQ(d, trees.duration_leaves.at(trees.DurationLeafName(n))) << n;
  }
  // An unseen triphone takes its leaf's durations, not its central phone's.
  AddTriphoneModels(trees, {"i-k+a", "t-k+a"}, &set);
  EXPECT_NEAR(set.Find("i-k+a")->durations[0].mean_frames, 8.0, 0.15);
  EXPECT_NEAR(set.Find("t-k+a")->durations[0].mean_frames, 3.0, 0.15);
  EXPECT_EQ(set.Find("k")->durations[0].mean_frames, 3.0);
  // The leaves come back from the set alone, as when models are read.
  StateTyingTrees restored = trees;
  restored.duration_leaves.clear();
  restored.RestoreDurationLeaves(set);
  EXPECT_EQ(restored, trees);
  // The duration tree's file, read back against the set.
  const std::filesystem::path path = TestDir("hmm") / "dur.inf";
  WriteDurationTree(trees, path);
  EXPECT_NE(ReadFile(path).find("{*}[2]\n{\n   0 \"L-vowel\""), std::string::npos) << ReadFile(path);
  StateTyingTrees read = trees;
  read.duration_tree = DecisionTree();
  read.duration_leaves.clear();
  ReadDurationTree(path, set, &read);
  EXPECT_EQ(read, trees);
}

TEST(DurationTying, HomogeneousDurationsMakeOneLeafAndBadInputIsNamed) {
  std::vector<std::string> names;
  HmmModelSet set = Triphones(&names);
  StateTyingTrees trees = TieTriphoneStates(RightStopStatistics(set, 20, 3), MakePhoneQuestions(Classes()), {}, &set);
  HmmStatistics same;
  for (size_t m = 0; m < set.models.size(); ++m) {
    if (set.models[m].name.find('+') == std::string::npos) continue;
    DurationAccumulator& a = same.Durations(static_cast<int>(m), 3);
    a.count = 4;
    a.sum.setConstant(4 * 5.0);
    a.sum_squares.setConstant(4 * 26.0);  // variance 1
  }
  StateTyingTrees one = trees;
  HmmModelSet tied = set;
  TieTriphoneDurations(same, {}, &tied, &one);
  EXPECT_EQ(one.duration_tree.NumLeaves(), 1);
  EXPECT_EQ(tied.Find("a-p+t")->durations[2].mean_frames, 5.0);
  // No statistics at all; bad options; a leaf no triphone reaches; a file
  // with other questions.
  HmmModelSet copy = set;
  StateTyingTrees t = trees;
  EXPECT_ERROR_CONTAINS(TieTriphoneDurations(HmmStatistics(), {}, &copy, &t), "no triphone has duration statistics");
  DurationTyingOptions bad;
  bad.variance_floor = 0;
  EXPECT_ERROR_CONTAINS(TieTriphoneDurations(same, bad, &copy, &t), "variance_floor must be finite and > 0");
  HmmModelSet phones_only = set;
  phones_only.models.resize(kPhones.size());
  StateTyingTrees unreached = one;
  EXPECT_ERROR_CONTAINS(unreached.RestoreDurationLeaves(phones_only), "no triphone of the model set reaches leaf");
  const std::filesystem::path path = TestDir("hmm") / "dur_other.inf";
  WriteDurationTree(one, path);
  StateTyingTrees other = trees;
  other.questions.pop_back();
  EXPECT_ERROR_CONTAINS(ReadDurationTree(path, tied, &other), "its QS lines differ from the state trees' questions");
  WriteFileAtomically(path, FormatStateTyingTrees(trees));
  EXPECT_ERROR_CONTAINS(ReadDurationTree(path, tied, &other), "expected one duration tree {*}[2], got 3 tree(s)");
}

TEST(DecisionTree, InvalidInput) {
  std::vector<std::string> names;
  HmmModelSet set = Triphones(&names);
  const HmmStatistics stats = RightStopStatistics(set, 10, 1);
  PhoneClassMap no_k = Classes();
  no_k.erase("k");
  HmmModelSet copy = set;
  EXPECT_ERROR_CONTAINS(TieTriphoneStates(stats, MakePhoneQuestions(no_k), {}, &copy),
                        "state tying: phone(s) not in the phone set: \"k\"; in 114 triphone(s): \"_-_+k\", ");
  EXPECT_EQ(copy, set);  // untouched
  EXPECT_ERROR_CONTAINS(TieTriphoneStates(HmmStatistics(), MakePhoneQuestions(Classes()), {}, &copy),
                        "no triphone has statistics for state 2");
  StateTyingOptions options;
  options.mdl_factor = 0;
  EXPECT_ERROR_CONTAINS(TieTriphoneStates(stats, MakePhoneQuestions(Classes()), options, &copy), "mdl_factor");
  // Tying twice: the states are shared already.
  TieTriphoneStates(stats, MakePhoneQuestions(Classes()), {}, &copy);
  EXPECT_ERROR_CONTAINS(TieTriphoneStates(stats, MakePhoneQuestions(Classes()), {}, &copy),
                        "expected untied triphone states");
}

// Utterances "_ phones _" from 3 phones whose states have distinct means:
// segments of 9 frames, 3 per state, noise σ = 0.3. Contexts do not matter.
std::vector<TrainingUtterance> MonophoneData(int num_utterances, uint64_t seed) {
  const std::vector<std::string> phones = {"_", "a", "p"};
  Rng rng(seed);
  std::vector<TrainingUtterance> data;
  for (int u = 0; u < num_utterances; ++u) {
    std::vector<int> sequence = {0};
    for (int k = 0; k < 6; ++k) sequence.push_back(1 + static_cast<int>(rng.UniformInt(2)));
    sequence.push_back(0);
    TrainingUtterance utt;
    utt.id = StrCat("u", u);
    utt.features.resize(static_cast<int64_t>(sequence.size()) * 9, 2);
    for (size_t k = 0; k < sequence.size(); ++k) {
      const int p = sequence[k];
      utt.segments.push_back({phones[static_cast<size_t>(p)], static_cast<int64_t>(k) * 9,
                              static_cast<int64_t>(k + 1) * 9});
      for (int f = 0; f < 9; ++f) {
        const int state = f / 3;
        utt.features(static_cast<int64_t>(k) * 9 + f, 0) = rng.Normal(4.0 * p + state, 0.3);
        utt.features(static_cast<int64_t>(k) * 9 + f, 1) = rng.Normal(-2.0 * state + p, 0.3);
      }
    }
    utt.valid.assign(static_cast<size_t>(utt.features.rows()), 1);
    data.push_back(std::move(utt));
  }
  return data;
}

// The whole recipe on data whose contexts carry no information: embedded
// statistics of the untied triphones (the same on 1 and 2 threads), tying
// (one leaf per central phone and state, the same on 1 and 2 threads), then
// HERest of the tied set.
TEST(DecisionTree, TyingRecipeIsDeterministic) {
  const std::vector<TrainingUtterance> data = MonophoneData(60, 5);
  HmmTrainingOptions options;
  options.max_iterations = 3;
  HmmModelSet mono;
  InitializeModels(data, {"_", "a", "p"}, options, &mono);
  ReestimateEmbedded(data, options, &mono);
  const std::vector<TrainingUtterance> tri = WithTriphoneLabels(data);
  const HmmModelSet untied = CloneTriphones(mono, DistinctLabels(tri));
  HmmTrainingOptions two = options;
  two.num_threads = 2;
  const HmmStatistics s1 = AccumulateEmbedded(tri, options, untied);
  const HmmStatistics s2 = AccumulateEmbedded(tri, two, untied);
  ASSERT_EQ(s1.states.size(), s2.states.size());
  for (const auto& [id, a] : s1.states) {
    const StateAccumulator& b = s2.states.at(id);
    EXPECT_EQ(a.occupancy, b.occupancy);
    EXPECT_EQ(a.sum, b.sum);
    EXPECT_EQ(a.sum_squares, b.sum_squares);
  }
  EXPECT_EQ(s1.log_likelihood, s2.log_likelihood);
  EXPECT_EQ(s1.num_valid_frames, 60 * 8 * 9);

  const PhoneClassMap classes = {{"_", "silence"}, {"a", "vowel"}, {"p", "stop"}};
  StateTyingOptions one_thread;
  StateTyingOptions two_threads;
  two_threads.num_threads = 2;
  HmmModelSet a = untied;
  HmmModelSet b = untied;
  const StateTyingTrees ta = TieTriphoneStates(s1, MakePhoneQuestions(classes), one_thread, &a);
  const StateTyingTrees tb = TieTriphoneStates(s1, MakePhoneQuestions(classes), two_threads, &b);
  EXPECT_EQ(ta, tb);
  EXPECT_EQ(a, b);
  for (const DecisionTree& tree : ta.trees) {
    EXPECT_EQ(tree.NumLeaves(), 3) << FormatStateTyingTrees(ta);
    for (const DecisionTreeNode& node : tree.nodes) {
      if (!node.is_leaf()) {
        EXPECT_EQ(ta.questions[static_cast<size_t>(node.question)].position, ContextPosition::kCentre);
      }
    }
  }
  const double before = ScoreUtterances(a, tri, options).log_likelihood_per_frame;
  const TrainingSummary summary = ReestimateEmbedded(tri, options, &a);
  EXPECT_GE(summary.iterations.back().log_likelihood_per_frame, before - 1e-9);
  EXPECT_EQ(a.states.size(), 3u * 3u + 9u);
}

TEST(DecisionTreeIo, RoundTrip) {
  std::vector<std::string> names;
  HmmModelSet set = Triphones(&names);
  const HmmStatistics stats = RightStopStatistics(set, 40, 7);
  StateTyingOptions options;
  options.mdl_factor = 0.05;
  options.leaf_name_prefix = "cmp_";
  const StateTyingTrees trees = TieTriphoneStates(stats, MakePhoneQuestions(Classes(), {{"sound", {"vowel", "stop"}}}),
                                                  options, &set);
  ASSERT_GT(trees.trees[0].nodes.size(), 5u);
  const std::filesystem::path path = TestDir("hmm") / "trees.inf";
  WriteStateTyingTrees(trees, path);
  const StateTyingTrees read = ReadStateTyingTrees(path);
  EXPECT_EQ(read, trees);
  EXPECT_EQ(FormatStateTyingTrees(read), ReadFile(path));
  // HTS layout: QS lines with patterns, {*}[n] headers, "id question no yes".
  const std::string text = ReadFile(path);
  EXPECT_NE(text.find("QS \"L-stop\" { \"k-*\",\"p-*\",\"t-*\" }\n"), std::string::npos) << text;
  EXPECT_NE(text.find("QS \"C-a\" { \"*-a+*\" }\n"), std::string::npos);
  EXPECT_NE(text.find("QS \"R-x\" { \"*+x\" }\n"), std::string::npos);
  EXPECT_NE(text.find("{*}[2]\n{\n   0 \"R-stop\""), std::string::npos) << text;
  EXPECT_EQ(read.Phones(), (std::set<std::string>{"_", "a", "i", "k", "p", "t"}));
  for (const std::string& name : names) EXPECT_EQ(read.LeafNames(name), trees.LeafNames(name));

  // A single-leaf tree, unquoted patterns, comments, nodes out of order.
  const std::string hand =
      "// hand-written\n"
      "QS C-v { *-a+*, *-i+* }\n"
      "QS \"R-s\" { \"*+p\" }\n"
      "{*}[3]\n  \"s3_1\"\n"
      "{*}[2]\n{\n -1 \"R-s\" \"s2_1\" \"s2_2\"\n  0 \"C-v\" \"s2_3\" -1\n}\n";
  const StateTyingTrees h = ParseStateTyingTrees(hand, "hand.inf");
  ASSERT_EQ(h.num_states(), 2);
  EXPECT_EQ(h.trees[1].nodes.size(), 1u);
  EXPECT_EQ(h.LeafNames("p-a+p"), (std::vector<std::string>{"s2_2", "s3_1"}));
  EXPECT_EQ(h.LeafNames("p-a+a"), (std::vector<std::string>{"s2_1", "s3_1"}));
  EXPECT_EQ(h.LeafNames("x-p+x"), (std::vector<std::string>{"s2_3", "s3_1"}));
  EXPECT_EQ(ParseStateTyingTrees(FormatStateTyingTrees(h), "again"), h);
}

TEST(DecisionTreeIo, InvalidInput) {
  const std::string qs = "QS \"C-v\" { \"*-a+*\" }\n";
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees(qs + "{*}[2]\n{\n 0 \"C-zz\" \"a\" \"b\"\n}\n", "t.inf"),
                        "t.inf:4: node 0 asks question \"C-zz\", which no QS line defines");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees("QS \"C-v\" { \"a*\" }\n{*}[2] \"s\"\n", "t.inf"),
                        "t.inf:1: expected a pattern \"l-*\", \"*-c+*\" or \"*+r\" in QS \"C-v\", got \"a*\"");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees("QS \"v\" { \"*-a+*\", \"a-*\" }\n{*}[2] \"s\"\n", "t.inf"),
                        "t.inf:1: QS \"v\": pattern \"a-*\" is about another phone");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees(qs + "{*}[2]\n{\n 0 \"C-v\" -1 \"b\"\n}\n", "t.inf"),
                        "t.inf:2: the tree of state 2 refers to node -1, never defined");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees(qs + "{*}[2]\n{\n 0 \"C-v\" \"a\" \"a\"\n}\n", "t.inf"),
                        "t.inf: state tying trees: tree of state 2: leaf \"a\" is used twice");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees(qs + "{*}[3] \"s\"\n", "t.inf"), "tree 1 is for state 3, expected state 2");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees(qs, "t.inf"), "t.inf: expected at least one tree");
  EXPECT_ERROR_CONTAINS(ParseStateTyingTrees(qs + "{*}[2]\n{\n 0 \"C-v\" \"a\"\n", "t.inf"),
                        "t.inf:5: expected a child node id < 0 or a quoted leaf name (yes branch of node 0), got "
                        "the end of the file");
  EXPECT_ERROR_CONTAINS(ReadStateTyingTrees("/nonexistent/trees.inf"), "/nonexistent/trees.inf");
}

}  // namespace
}  // namespace facework
