#include "segmentation/edit_commands.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "core/error.h"
#include "tests/segmentation/test_util.h"

namespace facework {
namespace {

// phones: [0, 0.1) "_", [0.1, 0.25) "b", [0.25, 0.4) "a", [0.4, 0.6) "_";
// words: [0, 0.1) "", [0.1, 0.4) "ba", [0.4, 0.6) ""; events: points.
TierDocument Doc() {
  TierDocument doc(0.0, 0.6);
  doc.AddTier(IntervalTier::FromBoundaries("phones", {0.0, 0.1, 0.25, 0.4, 0.6}, {"_", "b", "a", "_"}));
  doc.AddTier(IntervalTier::FromBoundaries("words", {0.0, 0.1, 0.4, 0.6}, {"", "ba", ""}));
  doc.AddTier(PointTier("events", {{0.2, "click"}, {0.5, "x"}}));
  return doc;
}

// Applies the edit, checks `check` on the result, undoes, and expects the
// original document back exactly; then redoes and expects the same result.
template <typename Check>
void ApplyUndoRedo(TierEdit* edit, Check check) {
  TierDocument doc = Doc();
  const TierDocument original = doc;
  edit->Apply(&doc);
  check(doc);
  const TierDocument after = doc;
  edit->Undo(&doc);
  EXPECT_EQ(doc, original);
  edit->Apply(&doc);
  EXPECT_EQ(doc, after);
}

// Expects edit->Apply to throw facework::Error mentioning `needle` and to
// leave the document unchanged.
void ExpectRejected(TierEdit* edit, const std::string& needle) {
  TierDocument doc = Doc();
  const TierDocument original = doc;
  const std::string message = ErrorMessage([&] { edit->Apply(&doc); });
  EXPECT_NE(message.find(needle), std::string::npos) << message;
  EXPECT_EQ(doc, original);
}

TEST(IntervalTier, NearestAndFindBoundary) {
  const IntervalTier tier = *Doc().FindIntervalTier("phones");
  EXPECT_EQ(tier.NearestBoundary(-1.0), 0u);
  EXPECT_EQ(tier.NearestBoundary(0.04), 0u);
  EXPECT_EQ(tier.NearestBoundary(0.05), 0u);  // a tie goes to the earlier boundary
  EXPECT_EQ(tier.NearestBoundary(0.09), 1u);
  EXPECT_EQ(tier.NearestBoundary(0.5), 3u);
  EXPECT_EQ(tier.NearestBoundary(0.55), 4u);
  EXPECT_EQ(tier.NearestBoundary(9.0), 4u);
  EXPECT_FALSE(tier.NearestBoundary(std::nan("")));
  EXPECT_FALSE(IntervalTier().NearestBoundary(0.0));
  EXPECT_EQ(tier.FindBoundary(0.25), 2u);
  EXPECT_FALSE(tier.FindBoundary(0.26));
  EXPECT_EQ(tier.FindBoundary(0.26, 0.02), 2u);
}

TEST(TierDocument, ReplaceTierKeepsInvariants) {
  TierDocument doc = Doc();
  const TierDocument original = doc;
  EXPECT_NE(ErrorMessage([&] {
              doc.ReplaceTier(0, IntervalTier::FromBoundaries("words", {0, 1}, {"x"}));
            }).find("not used by another tier"),
            std::string::npos);
  EXPECT_NE(ErrorMessage([&] {
              doc.ReplaceTier(0, IntervalTier::FromBoundaries("phones", {0, 1}, {"x"}));
            }).find("within the document"),
            std::string::npos);
  EXPECT_EQ(doc, original);
  doc.ReplaceTier(2, IntervalTier::FromBoundaries("events", {0, 0.6}, {"x"}));  // the kind may change
  EXPECT_TRUE(doc.IsIntervalTier(2));
  doc.RemoveTier(1);
  EXPECT_EQ(doc.num_tiers(), 2u);
  EXPECT_EQ(doc.TierName(1), "events");
  EXPECT_THROW(doc.ReplaceTier(5, PointTier()), InternalError);
}

TEST(MoveBoundary, Nominal) {
  MoveBoundary move("phones", 2, 0.3);
  ApplyUndoRedo(&move, [](const TierDocument& doc) {
    const IntervalTier& phones = *doc.FindIntervalTier("phones");
    EXPECT_EQ(phones[1].end_s, 0.3);
    EXPECT_EQ(phones[2].start_s, 0.3);
    EXPECT_EQ(phones.Labels(), (std::vector<std::string>{"_", "b", "a", "_"}));
    EXPECT_EQ(*doc.FindIntervalTier("words"), *Doc().FindIntervalTier("words"));
  });
  EXPECT_EQ(move.applied_time_s(), 0.3);
  // The outer boundaries move within the document's range.
  MoveBoundary first("words", 0, 0.05);
  ApplyUndoRedo(&first, [](const TierDocument& doc) { EXPECT_EQ(doc.FindIntervalTier("words")->start_s(), 0.05); });
}

TEST(MoveBoundary, BoundedByNeighbours) {
  MoveBoundary onto_neighbour("phones", 2, 0.4);
  ExpectRejected(&onto_neighbour, "expected a time in (0.1, 0.4)");
  MoveBoundary past_neighbour("phones", 2, 0.05);
  ExpectRejected(&past_neighbour, "bounded by its neighbours");
  MoveBoundary past_document("phones", 4, 0.7);
  ExpectRejected(&past_document, "expected a time in (0.4, 0.6]");
  MoveBoundary out_of_range("phones", 5, 0.3);
  ExpectRejected(&out_of_range, "expected a boundary number 1..5, got 6");
  MoveBoundary nan("phones", 1, std::nan(""));
  ExpectRejected(&nan, "finite");
  MoveBoundary unknown("nope", 1, 0.2);
  ExpectRejected(&unknown, "\"nope\"");
  MoveBoundary point_tier("events", 1, 0.2);
  ExpectRejected(&point_tier, "expected an interval tier");
}

TEST(MoveBoundary, SnapsToFrameGrid) {
  SnapOptions snap;
  snap.frame_grid = TimeBase(100.0);
  MoveBoundary move("phones", 2, 0.2837, snap);
  ApplyUndoRedo(&move, [](const TierDocument& doc) {
    EXPECT_EQ(doc.FindIntervalTier("phones")->intervals()[2].start_s, TimeBase(100.0).SecondsAt(28));
  });
  // A grid with an offset: frames at 0.005 + k / 50.
  snap.frame_grid = TimeBase(50.0, 0.005);
  EXPECT_DOUBLE_EQ(SnapTime(Doc(), 0.2837, snap), 0.285);
}

TEST(MoveBoundary, SnapsToAnotherTier) {
  SnapOptions snap;
  snap.to_tier = "words";
  snap.tolerance_s = 0.02;
  snap.frame_grid = TimeBase(1000.0);
  // Within tolerance of the words boundary at 0.4: the tier wins over the grid.
  EXPECT_EQ(SnapTime(Doc(), 0.385, snap), 0.4);
  // Too far from any words boundary: falls back to the grid.
  EXPECT_DOUBLE_EQ(SnapTime(Doc(), 0.3333, snap), 0.333);
  snap.to_tier = "missing";
  EXPECT_THROW(SnapTime(Doc(), 0.3, snap), Error);
  snap.to_tier = "";
  snap.tolerance_s = -1;
  EXPECT_THROW(SnapTime(Doc(), 0.3, snap), Error);
  // Snapping to the words' 0.1 drags phones boundary 3 (0.25) onto its
  // neighbour: rejected, nothing changes.
  SnapOptions to_words;
  to_words.to_tier = "words";
  to_words.tolerance_s = 0.2;
  MoveBoundary move("phones", 2, 0.15, to_words);
  ExpectRejected(&move, "bounded by its neighbours");
}

TEST(InsertBoundary, Nominal) {
  InsertBoundary insert("phones", 0.3);
  ApplyUndoRedo(&insert, [](const TierDocument& doc) {
    const IntervalTier& phones = *doc.FindIntervalTier("phones");
    EXPECT_EQ(phones.Boundaries(), (std::vector<double>{0.0, 0.1, 0.25, 0.3, 0.4, 0.6}));
    EXPECT_EQ(phones.Labels(), (std::vector<std::string>{"_", "b", "a", "", "_"}));
  });
  InsertBoundary labelled("phones", 0.3, std::string("a1"), std::string("a2"));
  ApplyUndoRedo(&labelled, [](const TierDocument& doc) {
    EXPECT_EQ(doc.FindIntervalTier("phones")->Labels(), (std::vector<std::string>{"_", "b", "a1", "a2", "_"}));
  });
  InsertBoundary both_keep("phones", 0.3, std::nullopt, std::nullopt);
  ApplyUndoRedo(&both_keep, [](const TierDocument& doc) {
    EXPECT_EQ(doc.FindIntervalTier("phones")->Labels(), (std::vector<std::string>{"_", "b", "a", "a", "_"}));
  });
}

TEST(InsertBoundary, InvalidInput) {
  InsertBoundary on_boundary("phones", 0.25);
  ExpectRejected(&on_boundary, "strictly inside");
  InsertBoundary outside("phones", 0.7);
  ExpectRejected(&outside, "strictly inside");
  InsertBoundary nan("phones", std::nan(""));
  ExpectRejected(&nan, "strictly inside");
}

TEST(RemoveBoundary, MergedLabel) {
  const std::vector<std::pair<MergedLabel, std::string>> cases = {
      {MergedLabel::kLeft, "b"}, {MergedLabel::kRight, "a"}, {MergedLabel::kConcatenate, "b+a"}};
  for (const auto& [merged, merged_label] : cases) {
    const std::string label = merged_label;  // named: a C++17 lambda cannot capture bindings
    RemoveBoundary remove("phones", 2, merged, "+");
    ApplyUndoRedo(&remove, [&](const TierDocument& doc) {
      const IntervalTier& phones = *doc.FindIntervalTier("phones");
      EXPECT_EQ(phones.Boundaries(), (std::vector<double>{0.0, 0.1, 0.4, 0.6}));
      EXPECT_EQ(phones.Labels(), (std::vector<std::string>{"_", label, "_"}));
    });
  }
  RemoveBoundary first("phones", 0);
  ExpectRejected(&first, "expected an interior boundary number 2..4 to remove, got 1");
  RemoveBoundary last("phones", 4);
  ExpectRejected(&last, "got 5");
}

TEST(Relabel, BothKinds) {
  Relabel interval("words", 1, "pa");
  ApplyUndoRedo(&interval,
                [](const TierDocument& doc) { EXPECT_EQ(doc.FindIntervalTier("words")->intervals()[1].label, "pa"); });
  Relabel point("events", 0, "tap");
  ApplyUndoRedo(&point,
                [](const TierDocument& doc) { EXPECT_EQ(doc.FindPointTier("events")->points()[0].label, "tap"); });
  Relabel out_of_range("events", 2, "x");
  ExpectRejected(&out_of_range, "expected a point number 1..2, got 3");
}

TEST(ShiftTier, Nominal) {
  TierDocument doc(0.0, 2.0);
  doc.AddTier(IntervalTier::FromBoundaries("gestural", {0.1, 0.3, 0.7}, {"a", "b"}));
  doc.AddTier(PointTier("p", {{0.5, "x"}}));
  const TierDocument original = doc;
  ShiftTier shift("gestural", 0.04);
  shift.Apply(&doc);
  EXPECT_EQ(doc.FindIntervalTier("gestural")->Boundaries(), (std::vector<double>{0.1 + 0.04, 0.3 + 0.04, 0.7 + 0.04}));
  shift.Undo(&doc);
  EXPECT_EQ(doc, original);  // exact, not 0.1 + 0.04 - 0.04
  ShiftTier points("p", -0.5);
  points.Apply(&doc);
  EXPECT_EQ(doc.FindPointTier("p")->points()[0].time_s, 0.0);
  points.Undo(&doc);
  EXPECT_EQ(doc, original);
  ShiftTier too_far("gestural", -0.2);
  const std::string message = ErrorMessage([&] { too_far.Apply(&doc); });
  EXPECT_NE(message.find("within the document's [0, 2] s"), std::string::npos) << message;
  EXPECT_EQ(doc, original);
  ShiftTier infinite("gestural", INFINITY);
  EXPECT_THROW(infinite.Apply(&doc), Error);
  EXPECT_EQ(doc, original);
}

TEST(MoveLinkedBoundary, MovesSharedBoundary) {
  // phones boundary 4 (0.4) is also words boundary 3.
  MoveLinkedBoundary move("phones", 3, {"words"}, 0.45);
  ApplyUndoRedo(&move, [](const TierDocument& doc) {
    EXPECT_EQ(doc.FindIntervalTier("phones")->Boundaries(), (std::vector<double>{0.0, 0.1, 0.25, 0.45, 0.6}));
    EXPECT_EQ(doc.FindIntervalTier("words")->Boundaries(), (std::vector<double>{0.0, 0.1, 0.45, 0.6}));
  });
}

TEST(MoveLinkedBoundary, AllOrNothing) {
  // phones boundary 3 (0.25) is inside a word: no linked boundary.
  MoveLinkedBoundary unlinked("phones", 2, {"words"}, 0.3);
  ExpectRejected(&unlinked, "tier \"words\": expected a boundary at 0.25 s");
  MoveLinkedBoundary skipped("phones", 2, {"words"}, 0.3, {}, 0.0, true);
  ApplyUndoRedo(&skipped, [](const TierDocument& doc) {
    EXPECT_EQ(doc.FindIntervalTier("words")->Boundaries(), (std::vector<double>{0.0, 0.1, 0.4, 0.6}));
    EXPECT_EQ(doc.FindIntervalTier("phones")->intervals()[2].start_s, 0.3);
  });
  // Moving phones boundary 2 (0.1) to 0.3 crosses its neighbour 0.25 in
  // phones, although the words tier alone would allow it: words must not move.
  MoveLinkedBoundary crossing("phones", 1, {"words"}, 0.3);
  ExpectRejected(&crossing, "tier \"phones\": boundary 2");
  // Legal in phones, illegal in words: the words tier has a nearer neighbour.
  TierDocument doc(0.0, 1.0);
  doc.AddTier(IntervalTier::FromBoundaries("a", {0.0, 0.5, 1.0}, {"x", "y"}));
  doc.AddTier(IntervalTier::FromBoundaries("b", {0.0, 0.3, 0.5, 1.0}, {"x", "y", "z"}));
  const TierDocument original = doc;
  MoveLinkedBoundary move("a", 1, {"b"}, 0.2);
  EXPECT_THROW(move.Apply(&doc), Error);
  EXPECT_EQ(doc, original);
}

TEST(UndoStack, UndoRedoClean) {
  TierDocument doc = Doc();
  const TierDocument original = doc;
  UndoStack stack(&doc);
  EXPECT_TRUE(stack.IsClean());
  EXPECT_FALSE(stack.CanUndo());
  stack.Push(std::make_unique<InsertBoundary>("phones", 0.3));
  const TierDocument after_insert = doc;
  stack.Push(std::make_unique<Relabel>("phones", 3, "e"));
  const TierDocument after_relabel = doc;
  EXPECT_FALSE(stack.IsClean());
  EXPECT_EQ(stack.count(), 2u);
  EXPECT_EQ(stack.UndoText(), "Relabel 4 of \"phones\"");
  stack.SetClean();
  stack.Undo();
  EXPECT_EQ(doc, after_insert);
  EXPECT_FALSE(stack.IsClean());
  EXPECT_EQ(stack.RedoText(), "Relabel 4 of \"phones\"");
  stack.Undo();
  EXPECT_EQ(doc, original);
  stack.Undo();  // nothing left: no-op
  EXPECT_EQ(doc, original);
  stack.Redo();
  stack.Redo();
  EXPECT_EQ(doc, after_relabel);
  EXPECT_TRUE(stack.IsClean());
  // A failing push changes neither the document nor the stack.
  EXPECT_THROW(stack.Push(std::make_unique<MoveBoundary>("phones", 1, 5.0)), Error);
  EXPECT_EQ(doc, after_relabel);
  EXPECT_EQ(stack.count(), 2u);
  // Pushing after an undo drops the redo branch (and its clean state).
  stack.Undo();
  stack.Push(std::make_unique<ShiftTier>("events", 0.01));
  EXPECT_FALSE(stack.CanRedo());
  EXPECT_EQ(stack.count(), 2u);
  EXPECT_FALSE(stack.IsClean());
  stack.Undo();
  stack.Undo();
  EXPECT_EQ(doc, original);
  stack.Clear();
  EXPECT_TRUE(stack.IsClean());
  EXPECT_EQ(stack.count(), 0u);
}

TEST(UndoStack, MergesDrags) {
  TierDocument doc = Doc();
  const TierDocument original = doc;
  UndoStack stack(&doc);
  for (const double t : {0.26, 0.27, 0.3}) stack.Push(std::make_unique<MoveBoundary>("phones", 2, t));
  EXPECT_EQ(stack.count(), 1u);
  EXPECT_EQ(doc.FindIntervalTier("phones")->intervals()[2].start_s, 0.3);
  const TierDocument dragged = doc;
  stack.Undo();
  EXPECT_EQ(doc, original);
  stack.Redo();
  EXPECT_EQ(doc, dragged);
  // Another boundary does not merge; neither does a move after SetClean().
  stack.Push(std::make_unique<MoveBoundary>("phones", 1, 0.12));
  EXPECT_EQ(stack.count(), 2u);
  stack.SetClean();
  stack.Push(std::make_unique<MoveBoundary>("phones", 1, 0.13));
  EXPECT_EQ(stack.count(), 3u);
  // Linked moves merge too.
  stack.Push(std::make_unique<MoveLinkedBoundary>("phones", 3, std::vector<std::string>{"words"}, 0.45));
  stack.Push(std::make_unique<MoveLinkedBoundary>("phones", 3, std::vector<std::string>{"words"}, 0.5));
  EXPECT_EQ(stack.count(), 4u);
  EXPECT_EQ(doc.FindIntervalTier("words")->intervals()[2].start_s, 0.5);
  while (stack.CanUndo()) stack.Undo();
  EXPECT_EQ(doc, original);
}

// Random edit sequences: every state reached by undoing equals the state
// recorded before the corresponding push, exactly.
TEST(UndoStack, RandomSequencesUndoExactly) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> time(0.0, 0.6);
  for (int trial = 0; trial < 50; ++trial) {
    TierDocument doc = Doc();
    UndoStack stack(&doc);
    std::vector<TierDocument> history = {doc};
    for (int step = 0; step < 30; ++step) {
      std::unique_ptr<TierEdit> edit;
      const size_t n = doc.FindIntervalTier("phones")->size();
      switch (rng() % 6) {
        case 0:
          edit = std::make_unique<MoveBoundary>("phones", rng() % (n + 1), time(rng));
          break;
        case 1:
          edit = std::make_unique<InsertBoundary>("phones", time(rng));
          break;
        case 2:
          edit = std::make_unique<RemoveBoundary>("phones", rng() % (n + 1), MergedLabel::kConcatenate);
          break;
        case 3:
          edit = std::make_unique<Relabel>("phones", rng() % n, std::to_string(step));
          break;
        case 4:
          edit = std::make_unique<ShiftTier>("events", time(rng) - 0.3);
          break;
        default:
          edit = std::make_unique<MoveLinkedBoundary>("words", rng() % 4, std::vector<std::string>{"phones"}, time(rng),
                                                      SnapOptions{}, 0.0, true);
      }
      const TierDocument before = doc;
      const size_t count = stack.count();
      try {
        stack.Push(std::move(edit));
      } catch (const Error&) {
        EXPECT_EQ(doc, before);
        EXPECT_EQ(stack.count(), count);
        continue;
      }
      ASSERT_NO_THROW(doc.Check());
      if (stack.count() > count) {
        history.push_back(doc);
      } else {
        history.back() = doc;  // merged into the previous command
      }
    }
    for (size_t k = history.size() - 1; k > 0; --k) {
      EXPECT_EQ(doc, history[k]);
      stack.Undo();
    }
    EXPECT_EQ(doc, history[0]);
  }
}

}  // namespace
}  // namespace facework
