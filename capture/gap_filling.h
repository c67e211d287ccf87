#ifndef FACEWORK_CAPTURE_GAP_FILLING_H_
#define FACEWORK_CAPTURE_GAP_FILLING_H_

#include <cstdint>
#include <vector>

#include "capture/marker_set.h"
#include "core/job.h"

namespace facework {

// Gap filling of labelled 3-D markers. Every filled sample is marked filled
// (MarkerSet::SetFilled: valid, kSampleFilled, residual 0, no cameras), so
// it is never mistaken for a measurement, and only gaps are touched: a
// measured sample is never changed. A gap is a run of invalid frames with a
// valid sample on both sides; leading and trailing runs are not filled (there
// is nothing to interpolate towards). Each function returns the number of
// marker-frames it filled.

struct SplineFillOptions {
  int max_gap_frames = 10;  // longer gaps are left alone
  int support_frames = 6;   // valid samples used on each side of the gap
  // Markers are filled on this many threads (<= 0: all cores); each reads
  // and writes only itself, so results are identical for any count.
  int num_threads = 1;
  void Check() const;
};

// Natural cubic spline, per axis, through up to support_frames valid samples
// on each side of the gap (Vicon Nexus's "spline fill"). Progress: one unit
// per marker; cancellable.
int64_t FillGapsSpline(const SplineFillOptions& options, MarkerSet* set, const std::vector<int>& markers = {},
                       JobControl& job = NullJob());

struct RigidFillOptions {
  int max_gap_frames = 200;
  int min_donors = 3;  // markers of the body valid in both frames
  // Donors whose distances between the reference and the gap frame change
  // by more than this are not a rigid body there [m].
  double max_rigidity_error_m = 0.001;
  void Check() const;
};

// Rigid-body fill: a marker of a rigid body (e.g. the head's rigid beads)
// missing at frame f is carried from the nearest frame r where it and >= 3
// other body markers were measured, by the rigid motion (Kabsch) of those
// donors from r to f.
int64_t FillGapsRigid(const RigidFillOptions& options, const std::vector<int>& body, MarkerSet* set);

// Pattern fill from a donor marker that moves like the target (a neighbour
// on the same skin): inside each gap of the target that the donor covers,
// target(t) = donor(t) + offset(t), the offset interpolated linearly between
// its values at the gap's two ends.
int64_t FillGapsPattern(int target, int donor, int max_gap_frames, MarkerSet* set);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_GAP_FILLING_H_
