#include "hmm/htk_mmf_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <string>

#include "core/atomic_file.h"
#include "core/random.h"
#include "tests/hmm/random_set.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

// An MMF written by hand in the style of HTK and HTS: ~o with glued
// keywords, an unused variance floor macro (HTS's vFloors), a shared state
// and a shared matrix, keywords in mixed case, <NUMMIXES>/<MIXTURE>, a state
// on one line, optional <GCONST>s (log(2π) = 1.837877; a variance of
// 1/(2π) = 0.1591549 gives 0), and comments.
constexpr char kFixture[] = R"(# hand-written MMF, two streams of widths 2 and 1
~o
<STREAMINFO> 2 2 1
<MSDINFO> 2 0 0
<VECSIZE> 3<NULLD><USER_D_A><DIAGC>
~v "varFloor1"
<Variance> 2
 1.0e-02 1.0e-02
~s "shared_s2"
<STREAM> 1
<MEAN> 2
 1.0 -2.0
<VARIANCE> 2
 1.0 1.0
<GCONST> 3.675754e+00
<STREAM> 2
<MEAN> 1
 0.5
<VARIANCE> 1
 1.591549e-01
<GCONST> 0.0
~t "T_a"
<TRANSP> 4
 0.0 1.0 0.0 0.0
 0.0 0.7 0.3 0.0
 0.0 0.0 0.6 0.4
 0.0 0.0 0.0 0.0
~h "a"
<BEGINHMM>
<NUMSTATES> 4
<STATE> 2
~s "shared_s2"
<STATE> 3
<NumMixes> 1 1
<Stream> 1
<Mixture> 1 1.0
<Mean> 2
 0 0
<Variance> 2
 1 1
<Stream> 2
<Mean> 1 3
<Variance> 1 1
<GConst> 1.837877e+00
~t "T_a"
<ENDHMM>
~h "x-a+b"   # a triphone
<BeginHMM>
<NumStates> 4
<State> 2 ~s "shared_s2"
<State> 3
<Stream> 1 <Mean> 2 4 5 <Variance> 2 2 2
<Stream> 2 <Mean> 1 6 <Variance> 1 0.5
<TransP> 4
 0 1 0 0
 0 0.5 0.5 0
 0 0 0.9 0.1
 0 0 0 0
<EndHMM>
)";

TEST(HtkMmf, ReadsHandWrittenFixture) {
  const HmmModelSet set = ParseHtkMmf(kFixture, "fixture.mmf");
  EXPECT_EQ(set.vector_size, 3);
  EXPECT_EQ(set.stream_widths, (std::vector<int>{2, 1}));
  EXPECT_EQ(FormatHtkParmKind(set.parameter_kind), "USER_D_A");
  ASSERT_EQ(set.models.size(), 2u);
  EXPECT_EQ(set.models[0].name, "a");
  EXPECT_EQ(set.models[1].name, "x-a+b");
  // Pools in first-use order: the shared state, then a's and x-a+b's state 3.
  ASSERT_EQ(set.states.size(), 3u);
  EXPECT_EQ(set.models[0].state_ids, (std::vector<int>{0, 1}));
  EXPECT_EQ(set.models[1].state_ids, (std::vector<int>{0, 2}));
  EXPECT_EQ(set.state_names, (std::vector<std::string>{"shared_s2", "", ""}));
  EXPECT_EQ(set.states[0].mean, Eigen::Vector3d(1.0, -2.0, 0.5));
  EXPECT_EQ(set.states[0].variance, Eigen::Vector3d(1.0, 1.0, 0.1591549));
  EXPECT_EQ(set.states[1].mean, Eigen::Vector3d(0, 0, 3));
  EXPECT_EQ(set.states[2].mean, Eigen::Vector3d(4, 5, 6));
  EXPECT_EQ(set.states[2].variance, Eigen::Vector3d(2, 2, 0.5));
  ASSERT_EQ(set.transitions.size(), 2u);
  EXPECT_EQ(set.models[0].transition_id, 0);
  EXPECT_EQ(set.models[1].transition_id, 1);
  EXPECT_EQ(set.transition_names, (std::vector<std::string>{"T_a", ""}));
  EXPECT_EQ(set.transitions[0](1, 1), 0.7);
  EXPECT_EQ(set.transitions[0](2, 3), 0.4);
  EXPECT_EQ(set.transitions[1](2, 3), 0.1);
  EXPECT_TRUE(set.models[0].durations.empty());
}

TEST(HtkMmf, FixtureRoundTrip) {
  const HmmModelSet set = ParseHtkMmf(kFixture, "fixture.mmf");
  const std::string text = FormatHtkMmf(set);
  EXPECT_NE(text.find("~s \"shared_s2\"\n<STREAM> 1\n<MEAN> 2\n"), std::string::npos) << text;
  EXPECT_NE(text.find("~h \"x-a+b\"\n<BEGINHMM>\n<NUMSTATES> 4\n<STATE> 2\n~s \"shared_s2\"\n"), std::string::npos);
  EXPECT_NE(text.find("<VECSIZE> 3 <NULLD> <USER_D_A> <DIAGC>"), std::string::npos);
  EXPECT_EQ(ParseHtkMmf(text, "rewritten.mmf"), set);
}

TEST(HtkMmf, RoundTripIsExact) {
  HmmModelSet set = RandomSet(3);
  for (HmmModelSet::Model& m : set.models) m.durations.clear();
  const auto dir = TestDir("hmm");
  WriteHtkMmf(set, dir / "cmp.mmf");
  const HmmModelSet read = ReadHtkMmf(dir / "cmp.mmf");
  EXPECT_EQ(read, set);
  EXPECT_EQ(read.models[4].state_ids[1], read.models[3].state_ids[1]);
  EXPECT_EQ(read.models[4].transition_id, read.models[3].transition_id);
}

TEST(HtkMmf, DurationMmfRoundTrip) {
  const HmmModelSet set = RandomSet(4);
  // Durations need one N for all models: drop the 5-state silence.
  HmmModelSet three = set;
  three.models[0].durations.clear();
  const auto dir = TestDir("hmm");
  WriteHtkDurationMmf(three, dir / "dur.mmf");
  const std::string text = ReadFile(dir / "dur.mmf");
  EXPECT_NE(text.find("<STREAMINFO> 3 1 1 1\n<VECSIZE> 3 <NULLD> <USER> <DIAGC>"), std::string::npos) << text;
  EXPECT_NE(text.find("~h \"a\"\n<BEGINHMM>\n<NUMSTATES> 3\n<STATE> 2\n<STREAM> 1\n<MEAN> 1\n"), std::string::npos);
  HmmModelSet read = three;
  for (HmmModelSet::Model& m : read.models) m.durations.clear();
  ReadHtkDurationMmf(dir / "dur.mmf", &read);
  EXPECT_EQ(read, three);
}

TEST(HtkMmf, DurationMmfNeedsOneStateCount) {
  EXPECT_ERROR_CONTAINS(MakeDurationModelSet(RandomSet(5)), "expected the same number for every model");
  HmmModelSet set = RandomSet(5);
  for (HmmModelSet::Model& m : set.models) m.durations.clear();
  EXPECT_ERROR_CONTAINS(MakeDurationModelSet(set), "no model has durations");
}

TEST(HtkMmf, DurationModelOfUnknownPhone) {
  HmmModelSet set = RandomSet(6);
  set.models[0].durations.clear();
  const HmmModelSet durations = MakeDurationModelSet(set);
  HmmModelSet other = set;
  other.models.pop_back();
  const HmmModelSet before = other;
  EXPECT_ERROR_CONTAINS(ApplyDurationModelSet(durations, "dur.mmf", &other),
                        "dur.mmf: duration model \"a-b+x\" is not in the model set");
  EXPECT_EQ(other, before);  // left as it was
}

TEST(HtkMmf, UnnamedSharedEntriesGetMacroNames) {
  HmmModelSet set = RandomSet(7);
  set.state_names.clear();
  set.transition_names.clear();
  const std::string text = FormatHtkMmf(set);
  const HmmModelSet read = ParseHtkMmf(text, "x.mmf");
  // The tied state is now the macro "state<id>", everything else identical.
  const int tied = set.models[3].state_ids[1];
  EXPECT_NE(text.find(StrCat("~s \"state", tied, "\"")), std::string::npos);
  EXPECT_EQ(read.state_names.at(static_cast<size_t>(tied)), StrCat("state", tied));
  HmmModelSet renamed = set;
  renamed.state_names.assign(set.states.size(), "");
  renamed.state_names[static_cast<size_t>(tied)] = StrCat("state", tied);
  renamed.transition_names.assign(set.transitions.size(), "");
  renamed.transition_names[static_cast<size_t>(set.models[3].transition_id)] =
      StrCat("trans", set.models[3].transition_id);
  for (HmmModelSet::Model& m : renamed.models) m.durations.clear();
  EXPECT_EQ(read, renamed);
}

TEST(HtkMmf, NamesWithQuotesAndBackslashes) {
  HmmModelSet set = RandomSet(8);
  set.models[1].name = "we\"ird\\name";
  for (HmmModelSet::Model& m : set.models) m.durations.clear();
  EXPECT_EQ(ParseHtkMmf(FormatHtkMmf(set), "x.mmf").models[1].name, "we\"ird\\name");
}

// The fixture with one substitution, for the error tests.
std::string Edited(const std::string& from, const std::string& to) {
  std::string text = kFixture;
  const size_t pos = text.find(from);
  EXPECT_NE(pos, std::string::npos) << from;
  return text.replace(pos, from.size(), to);
}

TEST(HtkMmf, InvalidInput) {
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<GCONST> 3.675754e+00", "<GCONST> 4.5"), "f.mmf"),
                        "f.mmf:15: ~s \"shared_s2\" stream 1: <GCONST> 4.5 does not match the variances, expected "
                        "3.67575");
  MmfReadOptions lenient;
  lenient.check_gconst = false;
  EXPECT_NO_THROW(ParseHtkMmf(Edited("<GCONST> 3.675754e+00", "<GCONST> 4.5"), "f.mmf", lenient));
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<State> 2 ~s \"shared_s2\"", "<State> 2 ~s \"nope\""), "f.mmf"),
                        "f.mmf:50: ~s \"nope\" is not defined");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<Mean> 2 4 5", "<Mean> 3 4 5 6"), "f.mmf"),
                        "f.mmf:52: expected <MEAN> 2 for the ~h \"x-a+b\" state 3 stream 1 mean, got <MEAN> 3");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<NumMixes> 1 1", "<NumMixes> 2 1"), "f.mmf"),
                        "f.mmf:34: ~h \"a\" state 3: expected one mixture component per stream");
  EXPECT_ERROR_CONTAINS(
      ParseHtkMmf(Edited("<VECSIZE> 3<NULLD><USER_D_A><DIAGC>", "<VECSIZE> 3<NULLD><USER><FULLC>"), "f.mmf"),
      "f.mmf:5: expected <NULLD> and <DIAGC>, got <FULLC>");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<MSDINFO> 2 0 0", "<MSDINFO> 2 0 1"), "f.mmf"),
                        "f.mmf:4: expected stream 2 to be continuous");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited(" 0 0 0.9 0.1", " 0 0 0.9 0.2"), "f.mmf"),
                        "f.mmf: HMM set: transition matrix 1: row 2 must sum to 1");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<Variance> 1 0.5", "<Variance> 1 -0.5"), "f.mmf"),
                        "f.mmf:53: ~h \"x-a+b\" state 3 stream 2: variance 1 must be > 0, got -0.5");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<EndHMM>", "<ENDHM>"), "f.mmf"),
                        "f.mmf:59: expected <ENDHMM>, got <ENDHM>");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<Mean> 1 3", "<Mean> 1 x3"), "f.mmf"),
                        "f.mmf:42: expected element 1 of the ~h \"a\" state 3 stream 2 mean (a finite number), got "
                        "\"x3\"");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf("~o <USER>\n~h \"a\" <BEGINHMM>", "g.mmf"), "g.mmf:2: expected <NUMSTATES>");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf("~o <VECSIZE> 2 <USER>\n", "h.mmf"), "h.mmf: expected at least one HMM (~h)");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf("~o <VECSIZE> 2 <USER>\n~r \"tree\"", "h.mmf"),
                        "h.mmf:2: expected a macro of type ~o ~h ~s ~t ~v ~u ~m, got ~r");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("~h \"x-a+b\"", "~h \"a\""), "f.mmf"),
                        "f.mmf:47: ~h \"a\" is defined twice");
  // Sizes no file of this length can hold are refused before anything that
  // large is allocated (found by fuzz/fuzz_htk_mmf).
  EXPECT_ERROR_CONTAINS(ParseHtkMmf(Edited("<Mean> 2 4 5", "<Mean> 900000000 4 5"), "f.mmf"),
                        "f.mmf:52: the size of the ~h \"x-a+b\" state 3 stream 1 mean 900000000 needs 900000000 "
                        "numbers");
  EXPECT_ERROR_CONTAINS(ParseHtkMmf("~o <VECSIZE> 1 <USER>\n~t \"t\" <TRANSP> 60000 0 1", "t.mmf"),
                        "t.mmf:2: ~t \"t\": <TRANSP> 60000 needs 3600000000 numbers");
  EXPECT_ERROR_CONTAINS(
      ParseHtkMmf("~o <VECSIZE> 300000000 <USER>\n~h \"a\" <BEGINHMM> <NUMSTATES> 3\n<STATE> 2 <MEAN> 1 0", "v.mmf"),
      "v.mmf:3: ~h \"a\" state 2: <VECSIZE> 300000000 is longer than any mean or variance the rest of the file can "
      "hold");
}

TEST(HtkMmf, WriteIsAtomic) {
  const auto dir = TestDir("hmm");
  const HmmModelSet set = ParseHtkMmf(kFixture, "fixture.mmf");
  WriteHtkMmf(set, dir / "a.mmf");
  const std::string before = ReadFile(dir / "a.mmf");
  HmmModelSet bad = set;
  bad.states[0].variance[0] = 0.0;
  EXPECT_ERROR_CONTAINS(WriteHtkMmf(bad, dir / "a.mmf"), "HMM set: state 0 \"shared_s2\": variance 0 must be finite");
  EXPECT_EQ(ReadFile(dir / "a.mmf"), before);
}

TEST(HmmModelSet, CheckNamesTheProblem) {
  HmmModelSet set = ParseHtkMmf(kFixture, "fixture.mmf");
  EXPECT_NO_THROW(set.Check());
  EXPECT_EQ(set.Find("x-a+b"), &set.models[1]);
  EXPECT_EQ(set.Find("b"), nullptr);
  HmmModelSet bad = set;
  bad.models[1].state_ids[1] = 7;
  EXPECT_ERROR_CONTAINS(bad.Check(), "model \"x-a+b\": state 3 refers to state 7 of a pool of 3");
  bad = set;
  bad.models[1].name = "a";
  EXPECT_ERROR_CONTAINS(bad.Check(), "model \"a\": defined twice");
  bad = set;
  bad.models[0].durations = {{3.0, 1.0}};
  EXPECT_ERROR_CONTAINS(bad.Check(), "model \"a\": expected no durations or 2, got 1");
  bad = set;
  bad.stream_widths = {2, 2};
  EXPECT_ERROR_CONTAINS(bad.Check(), "stream widths sum to 4, expected the vector size 3");
  bad = set;
  bad.transitions[0](0, 0) = 0.5;
  bad.transitions[0](0, 1) = 0.5;
  EXPECT_ERROR_CONTAINS(bad.Check(), "transition matrix 0: entry (0, 0) must be 0");
}

TEST(DiagonalGaussian, LogDensityMatchesDefinition) {
  DiagonalGaussian g;
  g.mean = Eigen::Vector2d(1.0, -1.0);
  g.variance = Eigen::Vector2d(0.5, 2.0);
  const Eigen::Vector2d o(0.0, 1.0);
  const double expected = std::log(1.0 / std::sqrt(2 * M_PI * 0.5)) - 0.5 * 1.0 / 0.5 +
                          std::log(1.0 / std::sqrt(2 * M_PI * 2.0)) - 0.5 * 4.0 / 2.0;
  EXPECT_NEAR(g.LogDensity(o), expected, 1e-12);
}

}  // namespace
}  // namespace facework
