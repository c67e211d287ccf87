#ifndef FACEWORK_SEGMENTATION_EDIT_COMMANDS_H_
#define FACEWORK_SEGMENTATION_EDIT_COMMANDS_H_

#include <cstddef>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <variant>
#include <vector>

#include "core/time_base.h"
#include "core/undo_history.h"
#include "segmentation/tier.h"

namespace facework {

// Undoable edits of a TierDocument, free of Qt so that scripts and tests use
// them directly and the GUI wraps each one in a QUndoCommand (whose redo()
// calls Apply() and undo() calls Undo()).
//
// Every command names its tier by name (names are unique in a document and
// survive edits of other tiers) and obeys two rules:
//   - Apply() validates everything before it mutates: if it throws
//     facework::Error (an unknown tier, a boundary that would cross its
//     neighbour, a tier pushed outside the document), the document is left
//     exactly as it was (the strong exception guarantee).
//   - Undo(), called on the document as Apply() left it, restores it exactly
//     (operator== on the document holds, bit for bit), because a command
//     keeps the tiers it replaced rather than recomputing them. Apply() may be
//     called again after Undo() (redo) and gives the same result.
// Boundaries of an interval tier with n intervals are numbered 0..n: boundary
// b is the start of interval b, boundary n the end of the last interval.
// Intervals and points are numbered from 0 in the API and from 1 in messages,
// as Praat numbers them.

// One undoable edit of a TierDocument.
class TierEdit {
 public:
  virtual ~TierEdit() = default;

  // Performs the edit on *doc. Throws facework::Error and leaves *doc
  // unchanged if the edit is not possible on this document.
  virtual void Apply(TierDocument* doc) = 0;

  // Reverts the last Apply() on *doc, which must be in the state Apply() left
  // it in (an undo stack guarantees this). Throws facework::InternalError if
  // called without a preceding Apply().
  virtual void Undo(TierDocument* doc) = 0;

  // A short description for an undo menu ("Move boundary 3 of \"phones\"").
  virtual std::string Text() const = 0;

  // Commands of the same non-negative id may merge (QUndoCommand::id()):
  // successive moves of one boundary while dragging become one undo step.
  virtual int MergeId() const { return -1; }

  // Absorbs next, which was applied right after this command and has the
  // same MergeId(): afterwards Undo() of this command reverts both. Returns
  // false (and changes nothing) when the two cannot merge.
  virtual bool MergeWith(const TierEdit& next) {
    (void)next;
    return false;
  }
};

// Where a moved boundary may snap to, tried in this order: the nearest
// boundary of another interval tier (within tolerance_s), then the nearest
// frame of a frame grid. Without either, the time is used as given.
struct SnapOptions {
  // Name of an interval tier whose nearest boundary attracts the time when it
  // lies within tolerance_s; empty for no tier snapping.
  std::string to_tier;
  // Largest distance [s] at which a boundary of to_tier attracts; >= 0.
  double tolerance_s = 0.01;
  // A frame grid (e.g. the video's or the trajectory's time base): the time
  // moves to the nearest frame, SecondsAt(NearestFrame(t)). nullopt: none.
  std::optional<TimeBase> frame_grid;

  // Throws facework::Error unless tolerance_s is finite and >= 0.
  void Check() const;
};

// The time t_s after snapping (see SnapOptions) in doc. Throws
// facework::Error if options.to_tier is set but doc has no interval tier of
// that name, or options are invalid.
double SnapTime(const TierDocument& doc, double t_s, const SnapOptions& options);

// Moves boundary `boundary` of an interval tier to new_time_s (after
// snapping). The boundary stays strictly between its neighbours, so every
// interval keeps a positive duration: interior boundaries are bounded by the
// boundaries on either side, the first boundary by the document start and the
// second boundary, the last by the one before it and the document end.
// Otherwise Apply() throws facework::Error naming the bound. Consecutive
// moves of the same boundary of the same tier merge (dragging).
class MoveBoundary : public TierEdit {
 public:
  MoveBoundary(std::string tier, size_t boundary, double new_time_s, SnapOptions snap = {});
  void Apply(TierDocument* doc) override;
  void Undo(TierDocument* doc) override;
  std::string Text() const override;
  int MergeId() const override { return 1; }
  bool MergeWith(const TierEdit& next) override;
  // The time the boundary was moved to by the last Apply() (after snapping).
  double applied_time_s() const { return applied_time_s_; }

 private:
  std::string tier_;
  size_t boundary_;
  double new_time_s_;
  SnapOptions snap_;
  double applied_time_s_ = 0;
  std::optional<IntervalTier> before_;
};

// Splits the interval of an interval tier that contains time_s strictly
// inside it into [start, time_s) and [time_s, end). By default the left part
// keeps the label and the right part is unlabelled (""), as in Praat's
// TextGrid editor; left_label / right_label override either. Throws
// facework::Error if time_s is not strictly inside an interval (on a
// boundary, outside the tier, not finite).
class InsertBoundary : public TierEdit {
 public:
  InsertBoundary(std::string tier, double time_s, std::optional<std::string> left_label = std::nullopt,
                 std::optional<std::string> right_label = std::string());
  void Apply(TierDocument* doc) override;
  void Undo(TierDocument* doc) override;
  std::string Text() const override;

 private:
  std::string tier_;
  double time_s_;
  std::optional<std::string> left_label_;
  std::optional<std::string> right_label_;
  std::optional<IntervalTier> before_;
};

// Which label the interval made by removing a boundary carries.
enum class MergedLabel {
  kLeft,         // the left interval's (the default: the left absorbs the right)
  kRight,        // the right interval's
  kConcatenate,  // left + separator + right (Praat joins the texts this way)
};

// Removes interior boundary `boundary` (1..n-1) of an interval tier, merging
// intervals boundary-1 and boundary into one labelled as `merged` says.
// Throws facework::Error for the first or the last boundary (removing them
// would shrink the tier, not merge two intervals) or an index out of range.
class RemoveBoundary : public TierEdit {
 public:
  RemoveBoundary(std::string tier, size_t boundary, MergedLabel merged = MergedLabel::kLeft,
                 std::string separator = "");
  void Apply(TierDocument* doc) override;
  void Undo(TierDocument* doc) override;
  std::string Text() const override;

 private:
  std::string tier_;
  size_t boundary_;
  MergedLabel merged_;
  std::string separator_;
  std::optional<IntervalTier> before_;
};

// Sets the label of interval (or point) `index` of a tier of either kind.
// Throws facework::Error if the index is out of range.
class Relabel : public TierEdit {
 public:
  Relabel(std::string tier, size_t index, std::string label);
  void Apply(TierDocument* doc) override;
  void Undo(TierDocument* doc) override;
  std::string Text() const override;

 private:
  std::string tier_;
  size_t index_;
  std::string label_;
  std::optional<std::variant<IntervalTier, PointTier>> before_;
};

// Adds offset_s to every time of a tier of either kind (a constant lag, e.g.
// an audio/video synchronisation offset). Throws facework::Error if the
// shifted tier would leave the document's range, or offset_s is not finite.
// Floating-point addition may move two boundaries by slightly different
// amounts; the shifted tier is re-checked, and Undo() restores the original
// times exactly (it does not subtract).
class ShiftTier : public TierEdit {
 public:
  ShiftTier(std::string tier, double offset_s);
  void Apply(TierDocument* doc) override;
  void Undo(TierDocument* doc) override;
  std::string Text() const override;

 private:
  std::string tier_;
  double offset_s_;
  std::optional<std::variant<IntervalTier, PointTier>> before_;
};

// Moves one boundary in several linked interval tiers at once, e.g. a word
// boundary that is also a phone boundary: boundary `boundary` of the
// reference tier moves to new_time_s (after snapping), and so does, in each
// linked tier, the boundary at the same time (within link_tolerance_s; 0:
// exactly the same time, as boundaries shared by nested tiers are). Every
// moved boundary must stay strictly between its neighbours in its own tier.
// Throws facework::Error, and moves nothing, if a linked tier has no such
// boundary (unless skip_unlinked) or any tier's move is not possible.
class MoveLinkedBoundary : public TierEdit {
 public:
  MoveLinkedBoundary(std::string reference_tier, size_t boundary, std::vector<std::string> linked_tiers,
                     double new_time_s, SnapOptions snap = {}, double link_tolerance_s = 0.0,
                     bool skip_unlinked = false);
  void Apply(TierDocument* doc) override;
  void Undo(TierDocument* doc) override;
  std::string Text() const override;
  int MergeId() const override { return 2; }
  bool MergeWith(const TierEdit& next) override;

 private:
  std::string reference_;
  size_t boundary_;
  std::vector<std::string> linked_;
  double new_time_s_;
  SnapOptions snap_;
  double link_tolerance_s_;
  bool skip_unlinked_;
  // The replaced tiers, by document index, once applied.
  std::vector<std::pair<size_t, IntervalTier>> before_;
};

// The undo history of a TierDocument (core/undo_history.h).
using UndoStack = UndoHistory<TierDocument, TierEdit>;

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_EDIT_COMMANDS_H_
