#include "capture/track_edits.h"

#include <gtest/gtest.h>

#include <cmath>
#include <memory>
#include <random>
#include <string>
#include <vector>

#include "capture/session_tracking.h"
#include "core/error.h"

namespace facework {
namespace {

// Two cameras, four beads, 50 frames: every sample distinct, some gaps and
// some filled ones (unless not `with_filled`: tracks from `facework track`
// have none), so that a swap or a restore that mixes anything up shows.
TrackDocument MakeDocument(bool with_filled = true) {
  TrackDocument doc;
  doc.camera_ids = {"cam0", "cam1"};
  doc.bead_ids = {"b1", "b2", "b3", "b4"};
  for (int c = 0; c < 2; ++c) {
    Trajectory t(TimeBase(100.0), TrackChannelNames(doc.bead_ids), 50);
    for (int64_t f = 0; f < 50; ++f) {
      for (int k = 0; k < t.num_channels(); ++k) {
        if ((f + k + c) % 9 == 0) continue;  // a gap
        const double value = 1000.0 * c + 10.0 * k + 0.01 * static_cast<double>(f);
        if (with_filled && (f + k) % 17 == 0) {
          t.SetFilled(f, k, value);
        } else {
          t.Set(f, k, value);
        }
      }
    }
    doc.tracks.push_back(std::move(t));
  }
  return doc;
}

TEST(TrackEdits, SwapExchangesTwoBeadsInOneCameraOverTheRange) {
  const TrackDocument original = MakeDocument();
  TrackDocument doc = original;
  SwapBeadLabels swap("cam1", "b2", "b4", {10, 19});
  swap.Apply(&doc);
  for (int64_t f = 0; f < 50; ++f) {
    for (int k = 0; k < 12; ++k) {
      const int bead = k / 3, axis = k % 3;
      const bool swapped = f >= 10 && f <= 19 && (bead == 1 || bead == 3);
      const int from = swapped ? 3 * (bead == 1 ? 3 : 1) + axis : k;
      EXPECT_EQ(doc.tracks[1].flags(f, k), original.tracks[1].flags(f, from)) << f << " " << k;
      if (original.tracks[1].IsValid(f, from)) {
        EXPECT_EQ(doc.tracks[1].value(f, k), original.tracks[1].value(f, from)) << f << " " << k;
      }
    }
  }
  EXPECT_EQ(doc.tracks[0], original.tracks[0]);  // the other camera untouched
  EXPECT_EQ(swap.Text(), "Swap b2 and b4 in cam1, frames 10-19");
  EXPECT_EQ(swap.Spec(), "cam1:b2:b4:10-19");
  swap.Undo(&doc);
  EXPECT_EQ(doc, original);
  swap.Apply(&doc);  // redo
  SwapBeadLabels again("cam1", "b4", "b2", {10, 19});
  again.Apply(&doc);
  EXPECT_EQ(doc, original);  // a swap twice is no swap
}

TEST(TrackEdits, RemoveMakesGaps) {
  const TrackDocument original = MakeDocument();
  TrackDocument doc = original;
  RemoveBeadSamples remove("cam0", "b3", {7, 7});
  remove.Apply(&doc);
  for (int k = 0; k < 12; ++k) {
    for (int64_t f = 0; f < 50; ++f) {
      const bool removed = f == 7 && k / 3 == 2;
      EXPECT_EQ(doc.tracks[0].IsValid(f, k), !removed && original.tracks[0].IsValid(f, k)) << f << " " << k;
    }
  }
  EXPECT_EQ(remove.Spec(), "cam0:b3:7");
  remove.Undo(&doc);
  EXPECT_EQ(doc, original);
}

TEST(TrackEdits, RemovedSamplesCanBePutBack) {
  const TrackDocument original = MakeDocument(false);
  TrackDocument doc = original;
  RemoveBeadSamples remove("cam1", "b2", {20, 29});
  EXPECT_EQ(remove.removed(), nullptr);
  remove.Apply(&doc);
  const TrackDocument removed = doc;
  ASSERT_NE(remove.removed(), nullptr);
  // What a log keeps of it: the u, v, q values, NaN for the gaps.
  const SavedSamples& saved = *remove.removed();
  Trajectory::Matrix uvq(saved.values.rows(), 3);
  for (int64_t r = 0; r < uvq.rows(); ++r) {
    for (int k = 0; k < 3; ++k) {
      uvq(r, k) = saved.flags(r, k) & kSampleValid ? saved.values(r, k) : std::nan("");
    }
  }
  RestoreBeadSamples restore("cam1", "b2", saved.first, uvq);
  restore.Apply(&doc);
  EXPECT_EQ(doc, original);
  EXPECT_EQ(restore.Spec(), "cam1:b2:20-29");
  restore.Undo(&doc);
  EXPECT_EQ(doc, removed);
  // Not onto samples that are there.
  RestoreBeadSamples onto("cam1", "b2", 15, uvq);
  try {
    onto.Apply(&doc);
    ADD_FAILURE() << "no error";
  } catch (const Error& e) {
    EXPECT_NE(std::string(e.what()).find("has a sample at frame 15"), std::string::npos) << e.what();
  }
  EXPECT_EQ(doc, removed);
}

TEST(TrackEdits, BadEditsLeaveTheDocumentAsItWas) {
  const TrackDocument original = MakeDocument();
  TrackDocument doc = original;
  const auto expect_error = [&](TrackEdit&& edit, const std::string& fragment) {
    try {
      edit.Apply(&doc);
      ADD_FAILURE() << edit.Text() << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
    EXPECT_EQ(doc, original);
  };
  expect_error(SwapBeadLabels("cam9", "b1", "b2", {0, 1}),
               "no camera \"cam9\" in the tracks; expected one of cam0, cam1");
  expect_error(SwapBeadLabels("cam0", "b1", "b7", {0, 1}), "no bead \"b7\"");
  expect_error(SwapBeadLabels("cam0", "b1", "b1", {0, 1}), "bead \"b1\" twice");
  expect_error(SwapBeadLabels("cam0", "b1", "b2", {5, 50}), "frames 5-50 of camera cam0; expected a range within 0-49");
  expect_error(RemoveBeadSamples("cam1", "b1", {9, 3}), "frames 9-3 of camera cam1");
  for (const char* spec : {"cam0:b1:10-20", "cam0:b1:b2", "cam0:b1:b2:x-3", "cam0::b2:1-2", "cam0:b1:b2:1-2-3"}) {
    try {
      ParseSwapSpec(spec);
      ADD_FAILURE() << spec << ": no error";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(Quote(spec)), std::string::npos) << e.what();
    }
  }
  EXPECT_THROW(ParseRemoveSpec("cam0:b1"), Error);
  EXPECT_THROW(ParseRemoveSpec("cam0:b1:-4"), Error);
  EXPECT_EQ(ParseSwapSpec("cam1:b2:b4:10-19")->Spec(), "cam1:b2:b4:10-19");
  EXPECT_EQ(ParseRemoveSpec("cam0:b3:8")->Spec(), "cam0:b3:8");
}

// Random edits through the undo history, undone to the start and redone to
// the end, give back each state exactly.
TEST(TrackEdits, RandomHistoriesUndoAndRedoExactly) {
  const TrackDocument original = MakeDocument();
  TrackDocument doc = original;
  TrackUndoStack history(&doc);
  std::mt19937 rng(7);
  std::vector<TrackDocument> states = {doc};
  for (int i = 0; i < 40; ++i) {
    const std::string camera = rng() % 2 ? "cam1" : "cam0";
    const int64_t first = rng() % 50, last = first + rng() % (50 - first);
    const int a = static_cast<int>(rng() % 4), b = (a + 1 + static_cast<int>(rng() % 3)) % 4;
    if (rng() % 3) {
      history.Push(std::make_unique<SwapBeadLabels>(camera, doc.bead_ids[a], doc.bead_ids[b], FrameRange{first, last}));
    } else {
      history.Push(std::make_unique<RemoveBeadSamples>(camera, doc.bead_ids[a], FrameRange{first, last}));
    }
    states.push_back(doc);
  }
  EXPECT_EQ(history.Applied().size(), 40u);
  for (int i = 40; i > 0; --i) {
    history.Undo();
    EXPECT_EQ(doc, states[static_cast<size_t>(i - 1)]) << i;
  }
  EXPECT_EQ(doc, original);
  for (int i = 1; i <= 40; ++i) {
    history.Redo();
    EXPECT_EQ(doc, states[static_cast<size_t>(i)]) << i;
  }
}

}  // namespace
}  // namespace facework
