#ifndef FACEWORK_CAPTURE_TRACK_EDITS_H_
#define FACEWORK_CAPTURE_TRACK_EDITS_H_

#include <cstdint>
#include <filesystem>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "capture/session.h"
#include "core/trajectory.h"
#include "core/undo_history.h"

namespace facework {

// Hand corrections of the 2-D bead labelling, free of Qt: what the GUI's
// camera views edit, and `facework fix-tracks` from the command line. The
// tracker leaves what it cannot tell apart as gaps and reports likely swaps
// (derived/tracks/events.csv); a user then swaps two beads' labels over the
// frames where they were crossed, or removes a wrong label, and triangulates
// again.
//
// The document is a session's labelled 2-D tracks as `facework track` writes
// them (per camera, channels <bead>.u, <bead>.v, <bead>.q). Edits follow
// the rules of segmentation/edit_commands.h: Apply() validates before it
// mutates (facework::Error, document unchanged), Undo() restores the
// document exactly (operator== holds), Apply() again redoes.
struct TrackDocument {
  std::vector<std::string> camera_ids;  // session order
  std::vector<std::string> bead_ids;    // session order
  std::vector<Trajectory> tracks;       // per camera

  // Indices by id; errors name the id and list the known ones.
  int Camera(const std::string& id) const;
  int Bead(const std::string& id) const;
  bool operator==(const TrackDocument& other) const;
};

// The tracks in `folder` (ReadSessionTracks) with the session's ids.
TrackDocument ReadTrackDocument(const Session& session, const std::filesystem::path& folder);
// Writes every camera's tracks back into `folder`, each file atomically.
void WriteTrackDocument(const TrackDocument& doc, const std::filesystem::path& folder);

// One undoable edit of a TrackDocument.
class TrackEdit {
 public:
  virtual ~TrackEdit() = default;
  virtual void Apply(TrackDocument* doc) = 0;
  virtual void Undo(TrackDocument* doc) = 0;
  virtual std::string Text() const = 0;
  // Never merged: each hand correction is its own undo step.
  int MergeId() const { return -1; }
  bool MergeWith(const TrackEdit&) { return false; }
  // The edit as `facework fix-tracks` takes it, e.g. "cam1:b012:b013:100-200",
  // and its kind: "swap", "remove" (the flags that take such a spec) or
  // "restore".
  virtual std::string Spec() const = 0;
  virtual std::string Kind() const = 0;
};

// Frames [first, last] of a camera's tracks (both included).
struct FrameRange {
  int64_t first = 0;
  int64_t last = 0;
};

// The samples of some channels over a frame range, to restore them exactly.
struct SavedSamples {
  int camera = -1;
  int64_t first = 0;
  std::vector<int> channels;
  Trajectory::Matrix values;
  Trajectory::FlagMatrix flags;
};

// Exchanges two beads' samples (u, v, q and their validity) in one camera
// over a frame range: the tracker followed each with the other's label.
// Errors: an unknown camera or bead, the same bead twice, a range outside
// the tracks or reversed.
class SwapBeadLabels : public TrackEdit {
 public:
  SwapBeadLabels(std::string camera, std::string bead_a, std::string bead_b, FrameRange frames);
  void Apply(TrackDocument* doc) override;
  void Undo(TrackDocument* doc) override;
  std::string Text() const override;
  std::string Spec() const override;
  std::string Kind() const override { return "swap"; }

 private:
  std::string camera_, bead_a_, bead_b_;
  FrameRange frames_;
  std::optional<SavedSamples> before_;
};

// Turns one bead's samples in one camera over a frame range into gaps: a
// label that is wrong and has no right owner. Errors as SwapBeadLabels.
class RemoveBeadSamples : public TrackEdit {
 public:
  RemoveBeadSamples(std::string camera, std::string bead, FrameRange frames);
  void Apply(TrackDocument* doc) override;
  void Undo(TrackDocument* doc) override;
  std::string Text() const override;
  std::string Spec() const override;
  std::string Kind() const override { return "remove"; }
  // After Apply(): the samples it removed (channels u, v, q of the bead over
  // the range, gaps included), e.g. to log them for an undo in a later run.
  const SavedSamples* removed() const { return before_ ? &*before_ : nullptr; }

 private:
  std::string camera_, bead_;
  FrameRange frames_;
  std::optional<SavedSamples> before_;
};

// Puts back samples a RemoveBeadSamples took: per frame from `first`, the
// bead's u, v, q (NaN: a gap), as measured samples (2-D tracks have no
// gap-filled ones). Errors as SwapBeadLabels, and when a sample it would
// write is not a gap (the tracks changed since).
class RestoreBeadSamples : public TrackEdit {
 public:
  RestoreBeadSamples(std::string camera, std::string bead, int64_t first, Trajectory::Matrix uvq);
  void Apply(TrackDocument* doc) override;
  void Undo(TrackDocument* doc) override;
  std::string Text() const override;
  std::string Spec() const override;
  std::string Kind() const override { return "restore"; }

 private:
  std::string camera_, bead_;
  int64_t first_;
  Trajectory::Matrix uvq_;
  std::optional<SavedSamples> before_;
};

// Parses "CAMERA:BEAD_A:BEAD_B:FIRST-LAST" (a swap) or "CAMERA:BEAD:FIRST-LAST"
// (a removal; FIRST-LAST may be one frame, "FIRST"). Errors quote the spec and
// say what was expected.
std::unique_ptr<TrackEdit> ParseSwapSpec(const std::string& spec);
std::unique_ptr<TrackEdit> ParseRemoveSpec(const std::string& spec);

using TrackUndoStack = UndoHistory<TrackDocument, TrackEdit>;

}  // namespace facework

#endif  // FACEWORK_CAPTURE_TRACK_EDITS_H_
