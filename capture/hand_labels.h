#ifndef FACEWORK_CAPTURE_HAND_LABELS_H_
#define FACEWORK_CAPTURE_HAND_LABELS_H_

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>
#include <vector>

#include "capture/bead_detector.h"
#include "capture/session.h"

namespace facework {

// Frames labelled by hand: where the user saw some beads in some cameras of
// one or more frames (clicks, or a GUI's labelling). Tracking can start from
// the first of them instead of from the gluing chart's registration
// (TrackSessionOptions::hand_labels), for a face the chart does not fit; the
// later ones correct it, e.g. for beads hidden in the first.
struct HandLabel {
  int64_t frame = 0;
  int camera = -1;                                  // session camera index
  int bead = -1;                                    // session bead index
  Eigen::Vector2d pixel = Eigen::Vector2d::Zero();  // OpenCV convention
  int line = 0;                                     // in the source file, for messages
};

struct HandLabels {
  std::string source;             // file name, for messages
  std::vector<HandLabel> labels;  // in the file's order

  // The labelled frames, ascending, each once.
  std::vector<int64_t> Frames() const;
};

// Reads a hand-labels CSV: a header "frame,camera,bead,u,v", then one row a
// label (camera and bead by their session ids, u and v in pixels); blank
// lines and lines starting with '#' are skipped. Rows may name several
// frames, in any order. Errors (facework::Error) name the file and line: a
// missing header or field, an unknown camera or bead, a pixel that is not a
// finite number or lies outside the camera's image, a bead labelled twice in
// one camera of one frame, or no label at all.
HandLabels ParseHandLabels(std::string_view text, const std::string& source, const Session& session);
HandLabels ReadHandLabels(const std::filesystem::path& path, const Session& session);

// The detection each label of frame `frame` points at: labels[c][b] is the
// index into found[c] (that frame's detections) of the detection of bead b's
// colour nearest to the clicked pixel, or -1 where the bead was not labelled
// in that frame. A click need not be sub-pixel, only nearer to its bead than
// `snap_px`. Error (naming the file, line, bead and camera) when no detection
// of the bead's colour lies within `snap_px`, or when two labels take the
// same detection.
std::vector<std::vector<int>> SnapHandLabels(const HandLabels& hand, int64_t frame, const Session& session,
                                             const std::vector<std::vector<BeadDetection>>& found, double snap_px);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_HAND_LABELS_H_
