#include "capture/bead_detector.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

double HueDistance(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

// A horizontal run of same-colour pixels and its weighted moments.
struct Run {
  int y, x0, x1;  // [x0, x1]
  int colour;
  int parent;
  double w, wx, wy, wxx, wyy, wxy;
  int count;
};

int Find(std::vector<Run>& runs, int i) {
  while (runs[i].parent != i) {
    runs[i].parent = runs[runs[i].parent].parent;
    i = runs[i].parent;
  }
  return i;
}

void Unite(std::vector<Run>& runs, int a, int b) {
  a = Find(runs, a);
  b = Find(runs, b);
  if (a == b) return;
  if (a > b) std::swap(a, b);
  runs[b].parent = a;
}

}  // namespace

double HueDegrees(int b, int g, int r) {
  const int mx = std::max({b, g, r}), mn = std::min({b, g, r});
  const double c = mx - mn;
  if (c <= 0) return 0.0;
  double h;
  if (mx == r) {
    h = (g - b) / c;  // in [-1, 1]
  } else if (mx == g) {
    h = (b - r) / c + 2.0;
  } else {
    h = (r - g) / c + 4.0;
  }
  h *= 60.0;
  return h < 0 ? h + 360.0 : h;
}

BeadColourModel BeadColourModel::FromPalette(const std::vector<PaletteColour>& palette) {
  BeadColourModel model;
  for (const PaletteColour& p : palette) {
    model.names.push_back(p.name);
    model.hue_deg.push_back(HueDegrees(p.rgb[2], p.rgb[1], p.rgb[0]));
  }
  return model;
}

int BeadColourModel::Classify(double hue) const {
  int best = -1;
  double best_d = max_hue_distance_deg;
  for (size_t k = 0; k < hue_deg.size(); ++k) {
    const double d = HueDistance(hue, hue_deg[k]);
    if (d < best_d) {
      best_d = d;
      best = static_cast<int>(k);
    }
  }
  if (best >= 0 && HueDistance(hue, skin_hue_deg) < best_d) return -1;
  return best;
}

void BeadColourModel::Learn(const std::vector<cv::Mat>& frames, int min_chroma) {
  // Circular k-means on hue: centres are the palette's hues and skin's.
  std::vector<double> hues;
  for (const cv::Mat& f : frames) {
    for (int y = 0; y < f.rows; y += 2) {
      const uint8_t* p = f.ptr<uint8_t>(y);
      for (int x = 0; x < f.cols; x += 2) {
        const int b = p[3 * x], g = p[3 * x + 1], r = p[3 * x + 2];
        if (std::max({b, g, r}) - std::min({b, g, r}) >= min_chroma) hues.push_back(HueDegrees(b, g, r));
      }
    }
  }
  if (hues.empty()) return;
  std::vector<double> centres = hue_deg;
  centres.push_back(skin_hue_deg);
  for (int iteration = 0; iteration < 10; ++iteration) {
    std::vector<double> sx(centres.size(), 0.0), sy(centres.size(), 0.0);
    for (const double h : hues) {
      size_t best = 0;
      for (size_t k = 1; k < centres.size(); ++k) {
        if (HueDistance(h, centres[k]) < HueDistance(h, centres[best])) best = k;
      }
      if (HueDistance(h, centres[best]) > 45.0) continue;  // belongs to nothing
      sx[best] += std::cos(h * M_PI / 180.0);
      sy[best] += std::sin(h * M_PI / 180.0);
    }
    for (size_t k = 0; k < centres.size(); ++k) {
      if (sx[k] == 0.0 && sy[k] == 0.0) continue;
      const double h = std::atan2(sy[k], sx[k]) * 180.0 / M_PI;
      centres[k] = h < 0 ? h + 360.0 : h;
    }
  }
  skin_hue_deg = centres.back();
  centres.pop_back();
  hue_deg = centres;
}

void BeadDetectorOptions::Check() const {
  if (min_chroma < 1 || min_chroma > 254)
    throw Error(StrCat("bead detector: min chroma must be in [1, 254], got ", min_chroma));
  if (!(min_area_px > 0 && max_area_px > min_area_px)) {
    throw Error(StrCat("bead detector: expected 0 < min area < max area, got ", min_area_px, " and ", max_area_px));
  }
  if (!(min_roundness >= 0 && min_roundness <= 1)) {
    throw Error(StrCat("bead detector: min roundness must be in [0, 1], got ", min_roundness));
  }
}

BeadDetector::BeadDetector(BeadColourModel model, BeadDetectorOptions options)
    : model_(std::move(model)), options_(options) {
  options_.Check();
  if (model_.hue_deg.empty()) throw Error("bead detector: the colour model has no colour");
  for (int i = 0; i < kHueBins; ++i)
    colour_of_hue_[i] = static_cast<int8_t>(model_.Classify((i + 0.5) * 360.0 / kHueBins));
}

int BeadDetector::ColourOf(const uint8_t* bgr) const {
  const double hue = HueDegrees(bgr[0], bgr[1], bgr[2]);
  return colour_of_hue_[std::min(kHueBins - 1, static_cast<int>(hue * (kHueBins / 360.0)))];
}

double BeadDetector::Weight(const uint8_t* bgr, int chroma) const {
  switch (options_.weight) {
    case BeadDetectorOptions::Weight::kUniform:
      return 1.0;
    case BeadDetectorOptions::Weight::kSaturation: {
      const double s = static_cast<double>(chroma) / std::max({bgr[0], bgr[1], bgr[2]});
      return std::clamp((s - options_.rim_saturation) / (options_.core_saturation - options_.rim_saturation), 0.05,
                        1.0);
    }
    case BeadDetectorOptions::Weight::kChroma:
    default:
      return chroma - options_.min_chroma + 1;
  }
}

void BeadDetector::DetectInSpans(const cv::Mat& bgr, const std::vector<Span>& spans, const std::vector<int>& row_spans,
                                 std::vector<BeadDetection>* out) const {
  const int threshold = options_.min_chroma;
  std::vector<Run> runs;
  size_t previous_begin = 0, previous_end = 0;
  for (int y = 0; y + 1 < static_cast<int>(row_spans.size()); ++y) {
    const uint8_t* row = bgr.ptr<uint8_t>(y);
    const size_t row_begin = runs.size();
    for (int s = row_spans[y]; s < row_spans[y + 1]; ++s) {
      const Span& span = spans[s];
      // Seeds are tested on even columns in every mode, so a window sees the
      // same runs as the full frame.
      int x = span.begin & ~1;
      const int x_end = span.end;
      int consumed = x - 2;  // the last pixel already in a run or rejected
      while (x < x_end) {
        // The full-frame work: skip pixels of low chroma, testing every other
        // one (a bead is several pixels wide) and stepping back one pixel when
        // a run may have started just before.
        const uint8_t* p = row + 3 * x;
        const int mx = std::max({p[0], p[1], p[2]});
        const int mn = std::min({p[0], p[1], p[2]});
        if (mx - mn < threshold) {
          consumed = x;
          x += 2;
          continue;
        }
        const int colour = ColourOf(p);
        if (colour < 0) {
          consumed = x;
          x += 2;
          continue;
        }
        if (x - 1 > consumed && x >= 1) {
          const uint8_t* b = row + 3 * (x - 1);
          const int cb = std::max({b[0], b[1], b[2]}) - std::min({b[0], b[1], b[2]});
          if (cb >= threshold && ColourOf(b) == colour) --x;
        }
        Run run{y, x, x, colour, static_cast<int>(runs.size()), 0, 0, 0, 0, 0, 0, 0};
        while (x < x_end) {
          const uint8_t* q = row + 3 * x;
          const int c = std::max({q[0], q[1], q[2]}) - std::min({q[0], q[1], q[2]});
          if (c < threshold || ColourOf(q) != colour) break;
          const double w = Weight(q, c);
          run.w += w;
          run.wx += w * x;
          run.wy += w * y;
          run.wxx += w * x * static_cast<double>(x);
          run.wyy += w * y * static_cast<double>(y);
          run.wxy += w * x * static_cast<double>(y);
          run.count++;
          run.x1 = x;
          ++x;
        }
        consumed = x;  // the pixel that ended the run was tested too
        runs.push_back(run);
        // 8-connected to same-colour runs of the previous row.
        for (size_t j = previous_begin; j < previous_end; ++j) {
          const Run& above = runs[j];
          if (above.colour == colour && above.x0 <= run.x1 + 1 && above.x1 >= run.x0 - 1) {
            Unite(runs, static_cast<int>(j), static_cast<int>(runs.size() - 1));
          }
        }
      }
    }
    previous_begin = row_begin;
    previous_end = runs.size();
  }
  // Sum the runs of each component into its root.
  for (size_t i = 0; i < runs.size(); ++i) {
    const int root = Find(runs, static_cast<int>(i));
    if (root == static_cast<int>(i)) continue;
    Run& r = runs[root];
    const Run& s = runs[i];
    r.w += s.w, r.wx += s.wx, r.wy += s.wy, r.wxx += s.wxx, r.wyy += s.wyy, r.wxy += s.wxy;
    r.count += s.count;
  }
  for (size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    if (r.parent != static_cast<int>(i) || r.w <= 0) continue;
    if (r.count < options_.min_area_px || r.count > options_.max_area_px) continue;
    const double cx = r.wx / r.w, cy = r.wy / r.w;
    const double sxx = r.wxx / r.w - cx * cx + 1.0 / 12, syy = r.wyy / r.w - cy * cy + 1.0 / 12;
    const double sxy = r.wxy / r.w - cx * cy;
    const double half_trace = 0.5 * (sxx + syy);
    const double root = std::sqrt(std::max(0.0, half_trace * half_trace - (sxx * syy - sxy * sxy)));
    const double major = half_trace + root, minor = std::max(0.0, half_trace - root);
    const double roundness = major > 0 ? std::sqrt(minor / major) : 0.0;
    if (roundness < options_.min_roundness) continue;
    BeadDetection d;
    d.centre_px = Eigen::Vector2d(cx, cy);
    d.colour = r.colour;
    d.area_px = r.count;
    d.roundness = roundness;
    d.confidence = std::min(1.0, roundness * std::min(1.0, r.count / (3.0 * options_.min_area_px)));
    out->push_back(d);
  }
}

std::vector<BeadDetection> BeadDetector::Detect(const cv::Mat& bgr) const {
  FACEWORK_CHECK(bgr.type() == CV_8UC3);
  std::vector<int> row_begin(bgr.rows + 1);
  for (int y = 0; y <= bgr.rows; ++y) row_begin[y] = y;
  std::vector<BeadDetection> out;
  DetectInSpans(bgr, std::vector<Span>(bgr.rows, Span{0, bgr.cols}), row_begin, &out);
  return out;
}

std::vector<BeadDetection> BeadDetector::DetectInRois(const cv::Mat& bgr, const std::vector<cv::Rect>& rois) const {
  FACEWORK_CHECK(bgr.type() == CV_8UC3);
  // The union of the windows as sorted, disjoint spans per row, so that each
  // pixel is scanned once and a bead inside overlapping windows is one blob.
  struct RowSpan {
    int y, begin, end;
  };
  std::vector<RowSpan> pieces;
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  for (const cv::Rect& r : rois) {
    const cv::Rect c = r & image;
    for (int y = c.y; y < c.y + c.height; ++y) pieces.push_back({y, c.x, c.x + c.width});
  }
  std::sort(pieces.begin(), pieces.end(),
            [](const RowSpan& a, const RowSpan& b) { return a.y != b.y ? a.y < b.y : a.begin < b.begin; });
  std::vector<Span> spans;
  std::vector<int> row_begin(bgr.rows + 1, 0);
  int last_y = -1;
  for (const RowSpan& p : pieces) {
    if (p.y == last_y && p.begin <= spans.back().end) {
      spans.back().end = std::max(spans.back().end, p.end);
      continue;
    }
    spans.push_back({p.begin, p.end});
    row_begin[p.y + 1]++;
    last_y = p.y;
  }
  for (int y = 0; y < bgr.rows; ++y) row_begin[y + 1] += row_begin[y];
  std::vector<BeadDetection> out;
  DetectInSpans(bgr, spans, row_begin, &out);
  return out;
}

}  // namespace facework
