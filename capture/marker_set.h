#ifndef FACEWORK_CAPTURE_MARKER_SET_H_
#define FACEWORK_CAPTURE_MARKER_SET_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "core/time_base.h"
#include "core/trajectory.h"

namespace facework {

// Labelled 3-D marker trajectories: what triangulation produces, gap filling
// edits, and C3D/TRC/CSV files hold.
//
// positions has three channels per marker, "<label>.x", "<label>.y",
// "<label>.z", in metres in the world (calibration) frame. A gap is an
// invalid sample (NaN); a gap-filled sample is valid and flagged filled
// (kSampleFilled), and every writer keeps that distinction where the format
// can (C3D: residual 0 = "interpolated", as Vicon writes it; CSV: the "f"
// suffix of trajectory CSV).
//
// residual_m and camera_mask are per frame x marker. residual_m is the
// marker's 3-D residual in metres (for triangulated beads: the RMS distance
// of the camera rays to the point; for C3D files: the stored residual
// converted to metres); NaN where unknown or in a gap, 0 for filled samples.
// camera_mask has bit i set when camera i contributed (C3D keeps the first 7).
// reprojection_px is, for triangulated beads, the RMS reprojection error in
// pixels over the cameras used; NaN where unknown (files that do not keep
// it), in a gap or for a filled sample.
struct MarkerSet {
  std::vector<std::string> labels;
  std::vector<std::string> descriptions;  // one per label; may be empty strings
  Trajectory positions;
  Eigen::MatrixXd residual_m;                                           // frames x markers
  Eigen::Matrix<uint32_t, Eigen::Dynamic, Eigen::Dynamic> camera_mask;  // frames x markers
  Eigen::MatrixXd reprojection_px;                                      // frames x markers
  // The file's first frame number (C3D header word 4 is 1-based); frame f of
  // positions is file frame first_frame + f. Trajectory time: positions'
  // time base.
  int64_t first_frame = 1;

  int num_markers() const { return static_cast<int>(labels.size()); }
  int64_t num_frames() const { return positions.num_frames(); }
  // Index of a label, or -1.
  int FindMarker(const std::string& label) const;
  bool IsValid(int64_t frame, int marker) const { return positions.IsValid(frame, 3 * marker); }
  bool IsFilled(int64_t frame, int marker) const { return positions.IsFilled(frame, 3 * marker); }
  Eigen::Vector3d Position(int64_t frame, int marker) const;
  // Sets a measured position (with its residual, cameras and reprojection
  // RMS), a filled one, or a gap.
  void SetMeasured(int64_t frame, int marker, const Eigen::Vector3d& position_m, double residual_m, uint32_t cameras,
                   double reprojection_px = std::numeric_limits<double>::quiet_NaN());
  void SetFilled(int64_t frame, int marker, const Eigen::Vector3d& position_m);
  void SetGap(int64_t frame, int marker);

  // Throws facework::InternalError when the sizes disagree or a marker's three
  // channels disagree on validity.
  void Check() const;
};

// An empty set (all gaps) of the given labels and frames.
MarkerSet MakeMarkerSet(const std::vector<std::string>& labels, const TimeBase& time_base, int64_t num_frames);

// The pipeline's own lossless store: <stem>.ftraj holds positions (with
// their flags) and <stem>_quality.ftraj the channels "<label>.residual_m",
// "<label>.cameras" (the mask as a number; NaN where unknown) and
// "<label>.reprojection_px" (a quality file of the first two only, as
// earlier versions wrote, reads with the reprojection unknown). Labels are
// the position channels' prefixes; descriptions are not kept. Errors name
// the file and what disagrees.
void WriteMarkerSetBinary(const MarkerSet& set, const std::filesystem::path& stem);
MarkerSet ReadMarkerSetBinary(const std::filesystem::path& stem);

// The channel names of positions for a list of labels.
std::vector<std::string> MarkerChannelNames(const std::vector<std::string>& labels);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_MARKER_SET_H_
