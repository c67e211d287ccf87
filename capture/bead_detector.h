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
  // In [0, 1]: size and roundness, halved for a blob less round than 0.8
  // (mostly a bead cut by an occluder or two beads that overlap) and lowered
  // by 0.7 for one touching a bead of another colour: partly hidden beads,
  // whose visible part is off-centre, score low.
  double confidence = 0.0;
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
  int min_chroma = 70;       // max - min of B, G, R for a bead pixel
  double min_area_px = 6.0;  // blobs outside [min, max] area are not beads
  double max_area_px = 400.0;
  double min_roundness = 0.35;  // minor/major axis ratio
  // How pixels weigh in the centroid: by chroma above the threshold, by
  // saturation ramped from rim_saturation to core_saturation (independent of
  // shading), or all alike.
  enum class Weight { kChroma, kSaturation, kUniform };
  Weight weight = Weight::kSaturation;
  double rim_saturation = 0.30;
  double core_saturation = 0.65;
  // Beads of one colour that touch in the image (neighbours on the lips,
  // one bead partly in front of another) make one blob. A blob less round
  // than `split_roundness` is cut across its major axis at the deepest valley
  // of its width profile when the valley is at most `split_valley` times the
  // lower of the peaks on its sides; each part is tested again (up to four
  // beads). Two equal discs whose centres are d apart have a valley of
  // sqrt(1 - (d / 2r)^2), so 0.8 splits them from d = 1.2 r, while one disc
  // or a motion-blurred streak has no valley. split_roundness 0 disables it.
  double split_roundness = 0.8;
  double split_valley = 0.8;
  // A blob that touches the image's border is cut by it: its centroid is not
  // the bead's, and what enters there is often no bead (the collar, clothes).
  // When true such blobs are not reported.
  bool reject_border_blobs = true;
  // Drop small blobs (under 3 min_area_px) that nearly touch a larger blob of
  // their colour: pieces of one bead cut off by a specular highlight or an
  // occluding edge (centres closer than the sum of the equivalent radii
  // sqrt(area / pi) + 1 px).
  bool drop_fragments = true;
  // A bead touching one of another colour (one partly in front of the
  // other) loses its side towards it: that side is hidden, or its pixels mix
  // the two colours (colour subsampling, anti-aliasing) into hues of either,
  // of neither or of skin. When true, the centre of such a blob is that of
  // the disc c, r that best fits the pixels' observed coverage (the
  // centroid's saturation weight) in the blob's box plus 3 px, leaving out
  // the pixels within 1 px of another bead's: a few Gauss-Newton steps on
  // sum (clamp(r - |p - c| + 1/2, 0, 1) - coverage(p))^2 from the centroid,
  // with a weak prior on r from the blob's spread along its major axis (a
  // disc cut up to its centre keeps the variance r^2 / 4 along the cut).
  // It adds about 15 % to the detector's full-frame time (bringing it to the
  // edge of 2000 frames/s on one core), so it is off here; tracking, which
  // waits on decoding anyway, turns it on (TrackingDetectorOptions()).
  bool fit_touching = false;
  void Check() const;
};

// Finds coloured beads: chroma threshold (one pass over the pixels, the only
// full-frame work, testing every other pixel), hue classification of the few
// chromatic pixels (integer arithmetic and tables, no division), connected
// components of each colour by run-length union-find, a centroid weighted by
// each pixel's saturation (so the anti-aliased rim counts in proportion),
// the split of blobs of beads that touch, and size and roundness filters.
// Thread-safe: Detect may be called from several threads (working memory is
// per thread and reused between calls).
class BeadDetector {
 public:
  BeadDetector(BeadColourModel model, BeadDetectorOptions options);

  // The whole frame (8-bit BGR).
  std::vector<BeadDetection> Detect(const cv::Mat& bgr) const;
  // Only inside the given windows (clipped to the image; overlapping windows
  // are merged so no bead is found twice). A bead cut by a window's edge is
  // found cut, so windows should hold a bead and its motion with a margin.
  // The work is proportional to the windows' area: no full-frame pass. A
  // blob wholly inside the windows is found exactly as by Detect.
  std::vector<BeadDetection> DetectInRois(const cv::Mat& bgr, const std::vector<cv::Rect>& rois) const;

  // Palette index of one pixel as the detector classifies it: -1 when its
  // chroma is below the threshold or its hue is skin's or no colour's.
  // Equals model().Classify() of the centre of the pixel's hue bin
  // (kHueBins over 360 degrees).
  int ClassifyPixel(int b, int g, int r) const;

  const BeadColourModel& model() const { return model_; }

  static constexpr int kHueBins = 720;

 private:
  // Spans (pixels [start, end) of a row) of row y are spans[row_begin[y] ..
  // row_begin[y + 1]), sorted and disjoint; row_begin has bgr.rows + 1
  // entries.
  void DetectInSpans(const cv::Mat& bgr, const cv::Range* spans, const int* row_begin,
                     std::vector<BeadDetection>* out) const;
  // Palette index of a pixel of the given max and chroma (> 0), or -1.
  int ColourOf(int b, int g, int r, int max, int chroma) const;
  // The centroid of the blob whose union-find root run is `root` (runs: the
  // detector's run list) over its pixels and the pixels of its colour within
  // one pixel of it, weighted by saturation; false when its box is too large.
  // `touching`: a pixel of another palette colour lies within 2 px.
  bool RefineCentre(const cv::Mat& bgr, const void* runs, int root, Eigen::Vector2d* centre, bool* touching) const;
  // Moves `centre` (the blob's refined centroid) to the centre of the disc
  // that best explains the coverage of the blob's colour around it, leaving
  // out the pixels next to other beads (see
  // BeadDetectorOptions::fit_touching); false, and `centre` unchanged, when
  // the fit fails or moves it too far.
  bool FitTouchingDisc(const cv::Mat& bgr, const void* runs, int root, Eigen::Vector2d* centre) const;
  // Applies RefineCentre to `d` and lowers its confidence when touching.
  void Refine(const cv::Mat& bgr, const void* runs, int root, BeadDetection* d) const;
  // Centroid weight of a pixel of the given max and chroma.
  float PixelWeight(int max, int chroma) const;
  std::array<int8_t, kHueBins + kHueBins / 3 + 1> colour_of_hue_{};  // hue bins -kHueBins / 6 .. 7 kHueBins / 6
  std::array<int32_t, 256> hue_scale_up_{};                          // ceil(kHueBins / 6 * 2^16 / chroma)
  std::array<int32_t, 256> hue_scale_down_{};                        // floor(kHueBins / 6 * 2^16 / chroma)
  std::array<float, 256> inverse_{};                                 // 1 / v
  float rim_saturation_ = 0.0f, saturation_ramp_ = 0.0f;
  BeadColourModel model_;
  BeadDetectorOptions options_;
};

// Hue in degrees [0, 360) of an 8-bit B, G, R triple (HSV hue).
double HueDegrees(int b, int g, int r);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_BEAD_DETECTOR_H_
