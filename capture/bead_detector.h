#ifndef FACEWORK_CAPTURE_BEAD_DETECTOR_H_
#define FACEWORK_CAPTURE_BEAD_DETECTOR_H_

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "capture/session.h"

namespace facework {

// One bead found in an image.
struct BeadDetection {
  Eigen::Vector2d centre_px;  // sub-pixel, OpenCV convention (pixel centres at integers)
  int colour = -1;            // index into the palette
  double area_px = 0.0;       // pixels of the blob
  double roundness = 0.0;     // minor / major axis of its second moments (1: a disc)
  double confidence = 0.0;    // in [0, 1]: size, roundness and colour fit
};

// How bead pixels look to one camera: a hue per palette colour, learnt from
// that camera's own frames (exposure and white balance differ per camera).
// A pixel is a bead candidate when its chroma (max - min of B, G, R) is high;
// it belongs to the palette colour of nearest hue, unless that is farther than
// `max_hue_distance_deg` or its hue is skin's (red-orange), which is rejected.
struct BeadColourModel {
  std::vector<std::string> names;  // palette order
  std::vector<double> hue_deg;     // learnt hue per colour
  double skin_hue_deg = 15.0;      // learnt hue of saturated skin and lips
  double max_hue_distance_deg = 30.0;

  // Nominal hues from the session palette.
  static BeadColourModel FromPalette(const std::vector<PaletteColour>& palette);
  // Refines the hues with k-means on the hue of chromatic pixels of a few
  // frames, seeded by the nominal hues and a skin cluster. Frames without
  // chromatic pixels leave the model as it was.
  void Learn(const std::vector<cv::Mat>& frames, int min_chroma);
  // Palette index of a chromatic pixel's hue, or -1 (skin or no colour).
  int Classify(double hue_deg) const;
};

struct BeadDetectorOptions {
  int min_chroma = 70;         // max - min of B, G, R for a bead pixel
  double min_area_px = 6.0;    // blobs outside [min, max] area are not beads
  double max_area_px = 400.0;
  double min_roundness = 0.35; // minor/major axis ratio
  // How pixels weigh in the centroid: by chroma above the threshold, by
  // saturation ramped from rim_saturation to core_saturation (independent of
  // shading), or all alike.
  enum class Weight { kChroma, kSaturation, kUniform };
  Weight weight = Weight::kSaturation;
  double rim_saturation = 0.30;
  double core_saturation = 0.65;
  void Check() const;
};

// Finds coloured beads: chroma threshold (one pass over the pixels, the only
// full-frame work), hue classification of the few chromatic pixels,
// connected components of each colour by run-length union-find, then a
// centroid weighted by each pixel's chroma above the threshold (so the
// anti-aliased rim counts in proportion), and size and roundness filters.
// Thread-safe: Detect may be called from several threads.
class BeadDetector {
 public:
  BeadDetector(BeadColourModel model, BeadDetectorOptions options);

  // The whole frame (8-bit BGR).
  std::vector<BeadDetection> Detect(const cv::Mat& bgr) const;
  // Only inside the given windows (clipped to the image; overlapping windows
  // are merged so no bead is found twice). A bead cut by a window's edge is
  // found cut, so windows should hold a bead and its motion with a margin.
  std::vector<BeadDetection> DetectInRois(const cv::Mat& bgr, const std::vector<cv::Rect>& rois) const;

  const BeadColourModel& model() const { return model_; }

 private:
  struct Span {
    int begin, end;  // pixels [begin, end) of a row
  };
  // Spans of row y are spans[row_begin[y] .. row_begin[y + 1]), sorted and
  // disjoint.
  void DetectInSpans(const cv::Mat& bgr, const std::vector<Span>& spans, const std::vector<int>& row_begin,
                     std::vector<BeadDetection>* out) const;
  double Weight(const uint8_t* bgr, int chroma) const;
  // Palette index of a chromatic pixel, through a table of hue bins.
  int ColourOf(const uint8_t* bgr) const;
  static constexpr int kHueBins = 720;
  std::array<int8_t, kHueBins> colour_of_hue_{};
  BeadColourModel model_;
  BeadDetectorOptions options_;
};

// Hue in degrees [0, 360) of an 8-bit B, G, R triple (HSV hue).
double HueDegrees(int b, int g, int r);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BEAD_DETECTOR_H_
