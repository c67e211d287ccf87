#include "capture/bead_detector.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>

#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include <Eigen/Cholesky>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {
// Pixels of a blob's colour this near it (chessboard distance) join its
// centroid, down to kRingMinChroma: the chroma threshold scales with the
// shading and cuts the dark side of a bead off (the centroid then leans
// towards the light by 0.1-0.2 px), while the saturation weight does not.
constexpr int kRingPx = 1;
constexpr int kRingMinChroma = 20;
// A pixel of another palette colour this near a blob marks it as touching
// another bead, often one partly in front of the other.
constexpr int kTouchPx = 2;
// Confidence factors: for a blob less round than kRoundBead (minor / major
// axis), and for one touching a bead of another colour.
constexpr double kRoundBead = 0.8;
constexpr double kElongatedConfidence = 0.5;
constexpr double kTouchingConfidence = 0.7;
// The largest blob box refined [px].
constexpr int kMaxRefineBox = 64;
// The disc fit of a blob touching another colour: pixels this far beyond the
// blob's box are fitted, except those within kHiddenPx of another bead's
// pixel; kFitIterations Gauss-Newton steps of at most kFitStepPx each, a
// result more than kMaxFitShiftPx from the centroid is not taken; the weight
// of the radius prior (in pixels' worth of residual).
constexpr int kFitMarginPx = 3;
constexpr int kHiddenPx = 1;
constexpr int kMaxFitBox = 64;
constexpr int kFitIterations = 6;
constexpr double kFitStepPx = 0.5;
constexpr double kMaxFitShiftPx = 2.5;
constexpr double kFitRadiusPrior = 0.1;
constexpr double kFitConvergedPx = 0.01;  // a step this small ends the fit

// Four floats processed together (GCC/Clang vector extensions: one SSE
// register on x86-64), for the disc fit's branch-free loop. Written out
// because GCC does not vectorise the same loop over a float array (std::sqrt's
// errno path is control flow); this took the fit from 130 to 75 us a frame.
typedef float Lanes __attribute__((vector_size(16)));
constexpr int kLanes = 4;

inline Lanes Sqrt(Lanes v) {
#if defined(__SSE2__)
  return _mm_sqrt_ps(v);
#else
  for (int l = 0; l < kLanes; ++l) v[l] = std::sqrt(v[l]);
  return v;
#endif
}

// Whether pixels x, x + 2 and x + 4 of a BGR row (at `p`, pixel x) all have
// a chroma (max - min of B, G, R) below `threshold` (1..255): the scan's
// background test for three of its tested pixels at once. Reads 16 bytes,
// so the caller makes sure pixel x + 5 exists.
inline bool ThreeBelowChroma(const uint8_t* p, int threshold) {
#if defined(__SSE2__)
  const __m128i v = _mm_loadu_si128(reinterpret_cast<const __m128i*>(p));
  const __m128i g = _mm_srli_si128(v, 1), r = _mm_srli_si128(v, 2);
  const __m128i chroma = _mm_subs_epu8(_mm_max_epu8(v, _mm_max_epu8(g, r)), _mm_min_epu8(v, _mm_min_epu8(g, r)));
  const __m128i at_least = _mm_cmpeq_epi8(_mm_max_epu8(chroma, _mm_set1_epi8(static_cast<char>(threshold))), chroma);
  return (_mm_movemask_epi8(at_least) & ((1 << 0) | (1 << 6) | (1 << 12))) == 0;
#else
  for (int k = 0; k < 3; ++k) {
    const uint8_t* q = p + 6 * k;
    if (std::max({q[0], q[1], q[2]}) - std::min({q[0], q[1], q[2]}) >= threshold) return false;
  }
  return true;
#endif
}

// Bits a..b (0 <= a <= b <= 63) of a row mask.
inline uint64_t RowBits(int a, int b) { return (~uint64_t{0} >> (63 - (b - a))) << a; }

// Index of the lowest set bit of a non-zero mask.
inline int LowestBit(uint64_t m) {
#if defined(__GNUC__) || defined(__clang__)
  return __builtin_ctzll(m);
#else
  int i = 0;
  while ((m & 1) == 0) m >>= 1, ++i;
  return i;
#endif
}

double HueDistance(double a, double b) {
  const double d = std::fmod(std::abs(a - b), 360.0);
  return d > 180.0 ? 360.0 - d : d;
}

// Weighted zeroth, first and second moments of a set of pixels.
struct Moments {
  double w = 0, wx = 0, wy = 0, wxx = 0, wyy = 0, wxy = 0;
  int count = 0;
  void Add(const Moments& m) {
    w += m.w, wx += m.wx, wy += m.wy, wxx += m.wxx, wyy += m.wyy, wxy += m.wxy;
    count += m.count;
  }
};

// Centre, covariance (with the 1/12 of a uniform pixel) and shape of a blob.
struct Shape {
  double cx = 0, cy = 0, sxx = 0, syy = 0, sxy = 0;
  double major = 0, minor = 0;  // eigenvalues of the covariance [px^2]
  double roundness = 0;         // sqrt(minor / major)
};

Shape ShapeOf(const Moments& m) {
  Shape s;
  s.cx = m.wx / m.w, s.cy = m.wy / m.w;
  s.sxx = m.wxx / m.w - s.cx * s.cx + 1.0 / 12, s.syy = m.wyy / m.w - s.cy * s.cy + 1.0 / 12;
  s.sxy = m.wxy / m.w - s.cx * s.cy;
  const double half_trace = 0.5 * (s.sxx + s.syy);
  const double root = std::sqrt(std::max(0.0, half_trace * half_trace - (s.sxx * s.syy - s.sxy * s.sxy)));
  s.major = half_trace + root, s.minor = std::max(0.0, half_trace - root);
  s.roundness = s.major > 0 ? std::sqrt(s.minor / s.major) : 0.0;
  return s;
}

// A horizontal run of same-colour pixels [x0, x1] of row y, a node of the
// union-find forest of connected components. Its moments are the run's own
// until the components are summed into their roots.
struct Run {
  int y, x0, x1;
  int colour;
  int parent;
  int next;        // the next run of the same component (a list from its root)
  bool on_border;  // touches the image's border
  Moments m;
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

// A pixel of a blob being split: position and centroid weight.
struct BlobPixel {
  int x, y;
  float w;
};

// Per-thread working memory, kept between calls: allocating it per frame
// costs more (page faults) than the detection itself.
struct Scratch {
  std::vector<Run> runs;
  std::vector<BlobPixel> pixels;
  std::vector<double> profile, left_peak;
  std::vector<int> roi_count;
  std::vector<cv::Rect> rois, sorted_rois;
  std::vector<int> row_begin, column_begin;
  std::vector<cv::Range> pieces, spans;
};

Scratch& ThreadScratch() {
  thread_local Scratch scratch;
  return scratch;
}

// Reads of window rows are requested this many rows ahead, for windows of at
// most kLongSpan pixels (the hardware prefetcher follows longer ones).
constexpr int kPrefetchRows = 4;
constexpr int kLongSpan = 256;

inline void Prefetch(const uint8_t* p) {
#if defined(__GNUC__) || defined(__clang__)
  __builtin_prefetch(p);
#else
  (void)p;
#endif
}

// A blob is split at most this many times over (into at most 2^depth beads).
constexpr int kMaxSplitDepth = 2;

void Emit(const BeadDetectorOptions& options, const Moments& m, const Shape& shape, int colour,
          std::vector<BeadDetection>* out) {
  if (shape.roundness < options.min_roundness) return;
  BeadDetection d;
  d.centre_px = Eigen::Vector2d(shape.cx, shape.cy);
  d.colour = colour;
  d.area_px = m.count;
  d.roundness = shape.roundness;
  // Blobs less round than a bead seen at up to about 35 degrees from its
  // normal are mostly beads cut by an occluder or two beads that overlap,
  // whose centroid is off the bead's centre.
  const double shape_fit = shape.roundness >= kRoundBead ? shape.roundness : kElongatedConfidence * shape.roundness;
  d.confidence = std::min(1.0, shape_fit * std::min(1.0, m.count / (3.0 * options.min_area_px)));
  out->push_back(d);
}

// Emits the blob of pixels [begin, end), split first, recursively, at the
// valleys of its width profile when it is elongated (several beads that
// touch in the image).
void SplitAndEmit(const BeadDetectorOptions& options, BlobPixel* begin, BlobPixel* end, int colour, int depth,
                  std::vector<BeadDetection>* out) {
  Moments m;
  for (const BlobPixel* p = begin; p != end; ++p) {
    const double w = p->w, x = p->x, y = p->y;
    m.w += w, m.wx += w * x, m.wy += w * y, m.wxx += w * x * x, m.wyy += w * y * y, m.wxy += w * x * y;
  }
  m.count = static_cast<int>(end - begin);
  const Shape shape = ShapeOf(m);
  if (depth >= kMaxSplitDepth || shape.roundness >= options.split_roundness || m.count < 2 * options.min_area_px) {
    Emit(options, m, shape, colour, out);
    return;
  }
  // The blob's width along its major axis: pixel counts splatted linearly
  // into 1-px bins of t = (p - centre) . axis. Two discs that touch give two
  // humps with a valley between; one disc or a motion-blurred streak gives
  // none.
  const double angle = 0.5 * std::atan2(2.0 * shape.sxy, shape.sxx - shape.syy);
  const double ex = std::cos(angle), ey = std::sin(angle);
  double t_min = 1e300, t_max = -1e300;
  for (const BlobPixel* p = begin; p != end; ++p) {
    const double t = (p->x - shape.cx) * ex + (p->y - shape.cy) * ey;
    t_min = std::min(t_min, t), t_max = std::max(t_max, t);
  }
  const int bins = static_cast<int>(t_max - t_min) + 3;
  std::vector<double>& profile = ThreadScratch().profile;
  profile.assign(bins, 0.0);
  for (const BlobPixel* p = begin; p != end; ++p) {
    const double u = (p->x - shape.cx) * ex + (p->y - shape.cy) * ey - t_min + 0.5;
    const int k = static_cast<int>(u);
    const double f = u - k;
    profile[k] += 1.0 - f;
    profile[k + 1] += f;
  }
  // The deepest valley relative to the lower of the highest peaks on its two
  // sides.
  int best = -1;
  double best_ratio = options.split_valley;
  std::vector<double>& left = ThreadScratch().left_peak;
  left.resize(bins);
  double peak = 0.0;
  for (int k = 0; k < bins; ++k) left[k] = peak = std::max(peak, profile[k]);
  peak = 0.0;
  for (int k = bins - 1; k > 0; --k) {
    peak = std::max(peak, profile[k]);
    if (k + 1 >= bins) continue;
    const double lower = std::min(left[k], peak);
    if (lower <= 0 || profile[k] >= lower) continue;
    const double ratio = profile[k] / lower;
    if (ratio < best_ratio) {
      best_ratio = ratio;
      best = k;
    }
  }
  if (best < 0) {
    Emit(options, m, shape, colour, out);
    return;
  }
  const double t_split = t_min + best - 0.5;
  BlobPixel* middle = std::stable_partition(
      begin, end, [&](const BlobPixel& p) { return (p.x - shape.cx) * ex + (p.y - shape.cy) * ey < t_split; });
  if (middle - begin < options.min_area_px || end - middle < options.min_area_px) {
    Emit(options, m, shape, colour, out);
    return;
  }
  SplitAndEmit(options, begin, middle, colour, depth + 1, out);
  SplitAndEmit(options, middle, end, colour, depth + 1, out);
}

// Drops the small blobs (under 3 min areas) that nearly touch a larger blob
// of their colour: pieces of one bead that a specular highlight or an
// occluding edge cut off. Blobs nearly touch when their centres are closer
// than the sum of their equivalent radii sqrt(area / pi) plus one pixel.
void DropFragments(const BeadDetectorOptions& options, std::vector<BeadDetection>* found) {
  const double small_area = 3.0 * options.min_area_px;
  std::vector<BeadDetection>& d = *found;
  std::vector<bool> drop(d.size(), false);
  bool any = false;
  for (size_t i = 0; i < d.size(); ++i) {
    if (d[i].area_px >= small_area) continue;
    const double ri = std::sqrt(d[i].area_px / M_PI);
    for (size_t j = 0; j < d.size(); ++j) {
      if (j == i || d[j].colour != d[i].colour || d[j].area_px <= d[i].area_px) continue;
      const double reach = ri + std::sqrt(d[j].area_px / M_PI) + 1.0;
      if ((d[j].centre_px - d[i].centre_px).squaredNorm() < reach * reach) {
        drop[i] = any = true;
        break;
      }
    }
  }
  if (!any) return;
  size_t kept = 0;
  for (size_t i = 0; i < d.size(); ++i) {
    if (!drop[i]) d[kept++] = d[i];
  }
  d.resize(kept);
}

// The bounding box of the blob whose union-find root run is `root`.
struct BlobBox {
  int x0, x1, y0, y1;
};

BlobBox BoxOf(const Run* runs, int root) {
  BlobBox b{std::numeric_limits<int>::max(), -1, std::numeric_limits<int>::max(), -1};
  for (int k = root; k >= 0; k = runs[k].next) {
    b.x0 = std::min(b.x0, runs[k].x0), b.x1 = std::max(b.x1, runs[k].x1);
    b.y0 = std::min(b.y0, runs[k].y), b.y1 = std::max(b.y1, runs[k].y);
  }
  return b;
}

// The blob's pixels as one bit a pixel per row of the h rows of a window
// whose corner is (bx0, by0) and that holds the blob.
void BlobRows(const Run* runs, int root, int bx0, int by0, int h, uint64_t* rows) {
  std::fill(rows, rows + h, uint64_t{0});
  for (int k = root; k >= 0; k = runs[k].next) rows[runs[k].y - by0] |= RowBits(runs[k].x0 - bx0, runs[k].x1 - bx0);
}

// The chessboard dilation by one pixel of h row masks, clipped to the
// window's columns `in_box`: a pixel is set when one of its 8 neighbours or
// itself is.
void DilateRows(const uint64_t* in, int h, uint64_t in_box, uint64_t* out) {
  for (int v = 0; v < h; ++v) {
    uint64_t m = in[v];
    if (v > 0) m |= in[v - 1];
    if (v + 1 < h) m |= in[v + 1];
    out[v] = (m | m << 1 | m >> 1) & in_box;
  }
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
  if (!(rim_saturation >= 0 && core_saturation > rim_saturation && core_saturation <= 1)) {
    throw Error(StrCat("bead detector: expected 0 <= rim saturation < core saturation <= 1, got ", rim_saturation,
                       " and ", core_saturation));
  }
  if (!(split_roundness >= 0 && split_roundness <= 1)) {
    throw Error(StrCat("bead detector: split roundness must be in [0, 1], got ", split_roundness));
  }
  if (!(split_valley > 0 && split_valley <= 1)) {
    throw Error(StrCat("bead detector: split valley must be in (0, 1], got ", split_valley));
  }
}

BeadDetector::BeadDetector(BeadColourModel model, BeadDetectorOptions options)
    : model_(std::move(model)), options_(options) {
  options_.Check();
  if (model_.hue_deg.empty()) throw Error("bead detector: the colour model has no colour");
  // Bins -kHueBins / 6 .. kHueBins + kHueBins / 6, so that the sector arithmetic
  // never wraps.
  for (int i = 0; i < static_cast<int>(colour_of_hue_.size()); ++i) {
    const int bin = (i - kHueBins / 6 + kHueBins) % kHueBins;
    colour_of_hue_[i] = static_cast<int8_t>(model_.Classify((bin + 0.5) * 360.0 / kHueBins));
  }
  // Hue bin of a pixel without division: a sector of 60 degrees holds
  // k = kHueBins / 6 bins, and bin = sector start + floor(k n / c), with n / c
  // in [-1, 1] the HSV ratio. k n / c is either an integer or at least 1 / c
  // >= 1 / 255 from one, and n * ceil(2^16 k / c) / 2^16 overestimates it by
  // less than 255 / 2^16 < 1 / 255, so its floor is exact for n >= 0; for
  // n < 0, the ceiling of -n * floor(2^16 k / c) / 2^16 is exact likewise.
  constexpr int kBinsPerSector = kHueBins / 6;
  for (int c = 1; c < 256; ++c) {
    hue_scale_up_[c] = (kBinsPerSector * 65536 + c - 1) / c;
    hue_scale_down_[c] = kBinsPerSector * 65536 / c;
    inverse_[c] = 1.0f / static_cast<float>(c);
  }
  rim_saturation_ = static_cast<float>(options_.rim_saturation);
  saturation_ramp_ = static_cast<float>(1.0 / (options_.core_saturation - options_.rim_saturation));
}

int BeadDetector::ClassifyPixel(int b, int g, int r) const {
  const int mx = std::max({b, g, r}), mn = std::min({b, g, r});
  return mx - mn >= options_.min_chroma ? ColourOf(b, g, r, mx, mx - mn) : -1;
}

inline int BeadDetector::ColourOf(int b, int g, int r, int mx, int chroma) const {
  // The same sector choice as HueDegrees (red first, then green), written as
  // selects: yellow and magenta pixels alternate between two maxima, which a
  // branch would mispredict.
  const bool red = mx == r, green = !red && mx == g;
  const int numerator = red ? g - b : (green ? b - r : r - g);
  const int start = red ? 0 : (green ? kHueBins / 3 : 2 * kHueBins / 3);
  // floor(kHueBins / 6 * numerator / chroma), exactly (see the constructor);
  // the table starts one sector before bin 0, so that nothing wraps.
  const int up = (numerator * hue_scale_up_[chroma]) >> 16;
  const int down = -((-numerator * hue_scale_down_[chroma] + 65535) >> 16);
  return colour_of_hue_[kHueBins / 6 + start + (numerator >= 0 ? up : down)];
}

inline float BeadDetector::PixelWeight(int mx, int chroma) const {
  switch (options_.weight) {
    case BeadDetectorOptions::Weight::kUniform:
      return 1.0f;
    case BeadDetectorOptions::Weight::kSaturation: {
      const float s = static_cast<float>(chroma) * inverse_[mx];
      return std::clamp((s - rim_saturation_) * saturation_ramp_, 0.05f, 1.0f);
    }
    case BeadDetectorOptions::Weight::kChroma:
    default:
      return static_cast<float>(chroma - options_.min_chroma + 1);
  }
}

void BeadDetector::DetectInSpans(const cv::Mat& bgr, const cv::Range* spans, const int* row_spans,
                                 std::vector<BeadDetection>* out) const {
  const int threshold = options_.min_chroma;
  const bool simd_threshold = threshold >= 1 && threshold <= 255;
  std::vector<Run>& runs = ThreadScratch().runs;
  runs.clear();
  size_t previous_begin = 0, previous_end = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    // Windows are short pieces of many rows, scattered in memory: ask for
    // the pieces of a few rows ahead so their reads overlap (the hardware
    // prefetcher only follows long runs).
    if (y + kPrefetchRows < bgr.rows) {
      const uint8_t* ahead = bgr.ptr<uint8_t>(y + kPrefetchRows);
      for (int s = row_spans[y + kPrefetchRows]; s < row_spans[y + kPrefetchRows + 1]; ++s) {
        if (spans[s].end - spans[s].start > kLongSpan) continue;
        for (int b = 3 * spans[s].start; b < 3 * spans[s].end + 63; b += 64) Prefetch(ahead + b);
        Prefetch(ahead + 3 * spans[s].end - 1);
      }
    }
    const size_t row_begin = runs.size();
    if (row_spans[y] == row_spans[y + 1]) {
      previous_begin = previous_end = row_begin;
      continue;
    }
    const uint8_t* row = bgr.ptr<uint8_t>(y);
    size_t above = previous_begin;  // first run of the previous row that may touch the next run
    int row_consumed = -3;          // the last pixel tested in this row's earlier spans
    for (int s = row_spans[y]; s < row_spans[y + 1]; ++s) {
      const cv::Range& span = spans[s];
      // Seeds are tested on even columns in every mode, so a window sees the
      // same runs as the full frame.
      int x = std::max(span.start & ~1, row_consumed + 1);
      const int x_end = span.end;
      int consumed = std::max(x - 2, row_consumed);  // the last pixel already in a run or rejected
      while (x < x_end) {
        // The full-frame work: skip pixels of low chroma, testing every other
        // one (a bead is several pixels wide) and stepping back one pixel when
        // a run may have started just before. Three tested pixels at a time
        // while they are all below the threshold, then one at a time.
        if (simd_threshold) {
          while (x + 4 < x_end && x + 5 < bgr.cols && ThreeBelowChroma(row + 3 * x, threshold)) {
            consumed = x + 4;
            x += 6;
          }
          if (x >= x_end) break;
        }
        const uint8_t* p = row + 3 * x;
        int mx = std::max({p[0], p[1], p[2]});
        int chroma = mx - std::min({p[0], p[1], p[2]});
        if (chroma < threshold) {
          consumed = x;
          x += 2;
          continue;
        }
        const int colour = ColourOf(p[0], p[1], p[2], mx, chroma);
        if (colour < 0) {
          consumed = x;
          x += 2;
          continue;
        }
        if (x - 1 > consumed && x >= 1) {
          const uint8_t* q = p - 3;
          const int mb = std::max({q[0], q[1], q[2]});
          const int cb = mb - std::min({q[0], q[1], q[2]});
          if (cb >= threshold && ColourOf(q[0], q[1], q[2], mb, cb) == colour) {
            --x;
            mx = mb, chroma = cb;
          }
        }
        // Moments about the run's first pixel in float (small numbers), made
        // absolute in double when the run ends.
        const int x0 = x;
        float w = 0.0f, wx = 0.0f, wxx = 0.0f;
        while (true) {
          const float pw = PixelWeight(mx, chroma);
          const float dx = static_cast<float>(x - x0);
          w += pw;
          wx += pw * dx;
          wxx += pw * dx * dx;
          if (++x >= x_end) break;
          const uint8_t* q = row + 3 * x;
          mx = std::max({q[0], q[1], q[2]});
          chroma = mx - std::min({q[0], q[1], q[2]});
          if (chroma < threshold || ColourOf(q[0], q[1], q[2], mx, chroma) != colour) break;
        }
        consumed = x;  // the pixel that ended the run was tested too
        Run run;
        run.y = y, run.x0 = x0, run.x1 = x - 1;
        run.colour = colour;
        run.parent = static_cast<int>(runs.size());
        run.next = -1;
        run.on_border = y == 0 || y == bgr.rows - 1 || x0 == 0 || x == bgr.cols;
        const double sx = x0, sy = y, dw = w, dwx = wx, dwxx = wxx;
        run.m.w = dw;
        run.m.wx = dwx + sx * dw;
        run.m.wy = sy * dw;
        run.m.wxx = dwxx + 2.0 * sx * dwx + sx * sx * dw;
        run.m.wyy = sy * sy * dw;
        run.m.wxy = sy * run.m.wx;
        run.m.count = x - x0;
        runs.push_back(run);
        // 8-connected to same-colour runs of the previous row. Both rows'
        // runs are sorted by x, so one pointer walks the previous row.
        while (above < previous_end && runs[above].x1 < run.x0 - 1) ++above;
        for (size_t j = above; j < previous_end && runs[j].x0 <= run.x1 + 1; ++j) {
          if (runs[j].colour == colour) Unite(runs, static_cast<int>(j), static_cast<int>(runs.size() - 1));
        }
      }
      row_consumed = consumed;
    }
    previous_begin = row_begin;
    previous_end = runs.size();
  }
  // Sum the runs of each component into its root and chain them into a list
  // (in run order, so the list is the same in both modes).
  for (size_t i = 0; i < runs.size(); ++i) {
    const int root = Find(runs, static_cast<int>(i));
    if (root == static_cast<int>(i)) continue;
    runs[i].parent = root;  // Find only halves the path
    runs[root].m.Add(runs[i].m);
    runs[root].on_border |= runs[i].on_border;
  }
  for (int i = static_cast<int>(runs.size()) - 1; i >= 0; --i) {
    const int root = runs[i].parent;  // the root, set by the loop above
    if (root == i) continue;
    runs[i].next = runs[root].next;
    runs[root].next = i;
  }
  std::vector<BlobPixel>& pixels = ThreadScratch().pixels;
  for (size_t i = 0; i < runs.size(); ++i) {
    const Run& r = runs[i];
    if (r.parent != static_cast<int>(i) || r.m.w <= 0) continue;
    if (r.m.count < options_.min_area_px || r.m.count > options_.max_area_px) continue;
    if (r.on_border && options_.reject_border_blobs) continue;
    const Shape shape = ShapeOf(r.m);
    if (shape.roundness >= options_.split_roundness || r.m.count < 2 * options_.min_area_px) {
      const size_t before = out->size();
      Emit(options_, r.m, shape, r.colour, out);
      if (out->size() > before) Refine(bgr, runs.data(), static_cast<int>(i), &out->back());
      continue;
    }
    // Perhaps several beads that touch: split at the valleys of the blob's
    // width profile, with the pixels and weights read again.
    pixels.clear();
    for (int k = static_cast<int>(i); k >= 0; k = runs[k].next) {
      const uint8_t* row = bgr.ptr<uint8_t>(runs[k].y);
      for (int x = runs[k].x0; x <= runs[k].x1; ++x) {
        const uint8_t* q = row + 3 * x;
        const int mx = std::max({q[0], q[1], q[2]});
        pixels.push_back({x, runs[k].y, PixelWeight(mx, mx - std::min({q[0], q[1], q[2]}))});
      }
    }
    const size_t before = out->size();
    SplitAndEmit(options_, pixels.data(), pixels.data() + pixels.size(), r.colour, 0, out);
    // Not split: one blob of low roundness, often a bead cut by an occluder
    // or two beads that overlap.
    if (out->size() == before + 1 && out->back().area_px == r.m.count) {
      Refine(bgr, runs.data(), static_cast<int>(i), &out->back());
    }
  }
  if (options_.drop_fragments) DropFragments(options_, out);
}

bool BeadDetector::RefineCentre(const cv::Mat& bgr, const void* runs_in, int root, Eigen::Vector2d* centre,
                                bool* touching) const {
  const Run* runs = static_cast<const Run*>(runs_in);
  const BlobBox box = BoxOf(runs, root);
  // The blob's box with a margin, one bit a pixel per row (at most 64 wide),
  // and its chessboard dilations by one and two pixels. Only the ring pixels
  // are then read.
  const int bx0 = std::max(0, box.x0 - kTouchPx), bx1 = std::min(bgr.cols - 1, box.x1 + kTouchPx);
  const int by0 = std::max(0, box.y0 - kTouchPx), by1 = std::min(bgr.rows - 1, box.y1 + kTouchPx);
  const int w = bx1 - bx0 + 1, h = by1 - by0 + 1;
  if (w > kMaxRefineBox || h > kMaxRefineBox) return false;
  static_assert(kMaxRefineBox <= 64 && kTouchPx == 2 && kRingPx == 1, "one 64-bit mask a row, rings of 1 and 2 px");
  uint64_t blob[kMaxRefineBox], near1[kMaxRefineBox], near2[kMaxRefineBox];
  BlobRows(runs, root, bx0, by0, h, blob);
  const uint64_t in_box = RowBits(0, w - 1);
  DilateRows(blob, h, in_box, near1);
  DilateRows(near1, h, in_box, near2);
  // The blob's own pixels are in its moments already (the root's, summed).
  const int own = runs[root].colour;
  const int min_chroma = options_.min_chroma;
  double sw = runs[root].m.w, sx = runs[root].m.wx, sy = runs[root].m.wy;
  bool touch = false;
  for (int v = 0; v < h; ++v) {
    const uint64_t ring = near1[v] & ~blob[v];
    // Pixels two away only tell whether another colour touches: once one
    // does, the ring alone is left to read.
    uint64_t todo = touch ? ring : near2[v] & ~blob[v];
    const uint8_t* row = bgr.ptr<uint8_t>(by0 + v) + 3 * bx0;
    while (todo != 0) {
      const int x = LowestBit(todo);
      todo &= todo - 1;
      const uint8_t* p = row + 3 * x;
      const int mx = std::max({p[0], p[1], p[2]}), chroma = mx - std::min({p[0], p[1], p[2]});
      if (chroma < kRingMinChroma) continue;
      const bool in_ring = (ring >> x) & 1;
      if (!in_ring && chroma < min_chroma) continue;
      const int colour = ColourOf(p[0], p[1], p[2], mx, chroma);
      if (colour != own) {
        if (colour >= 0 && chroma >= min_chroma && !touch) {
          touch = true;
          todo &= ring;
        }
        continue;
      }
      if (!in_ring) continue;
      const double weight = PixelWeight(mx, chroma);
      sw += weight, sx += weight * (bx0 + x), sy += weight * (by0 + v);
    }
  }
  *touching = touch;
  if (sw <= 0) return false;
  *centre = Eigen::Vector2d(sx / sw, sy / sw);
  return true;
}

bool BeadDetector::FitTouchingDisc(const cv::Mat& bgr, const void* runs_in, int root, Eigen::Vector2d* centre) const {
  const Run* runs = static_cast<const Run*>(runs_in);
  const int own = runs[root].colour;
  const BlobBox box = BoxOf(runs, root);
  const int x0 = box.x0, x1 = box.x1, y0 = box.y0, y1 = box.y1;
  // Pixels are read in the blob's box plus the fit's margin plus the mask's
  // reach, one bit a pixel per row.
  constexpr int kReach = kFitMarginPx + kHiddenPx;
  const int bx0 = std::max(0, x0 - kReach), bx1 = std::min(bgr.cols - 1, x1 + kReach);
  const int by0 = std::max(0, y0 - kReach), by1 = std::min(bgr.rows - 1, y1 + kReach);
  const int w = bx1 - bx0 + 1, h = by1 - by0 + 1;
  if (w > kMaxFitBox || h > kMaxFitBox) return false;
  static_assert(kMaxFitBox <= 64 && kHiddenPx == 1, "one 64-bit mask a row, a mask reach of one pixel");
  const uint64_t in_box = RowBits(0, w - 1);
  // The blob's pixels and its chessboard dilation by two: the pixels of its
  // colour there are its bead's; farther ones are other beads'.
  uint64_t blob[kMaxFitBox], near1[kMaxFitBox], near[kMaxFitBox], other[kMaxFitBox], hidden[kMaxFitBox];
  BlobRows(runs, root, bx0, by0, h, blob);
  DilateRows(blob, h, in_box, near1);
  DilateRows(near1, h, in_box, near);
  // The observed coverage (the centroid's weight, 0 off the bead's colour),
  // and the pixels of other beads: of another palette colour at the
  // detection threshold, or of this colour but apart from the blob.
  const int min_chroma = options_.min_chroma;
  float observed[kMaxFitBox * kMaxFitBox];
  Moments m;  // of the bead's pixels, in window coordinates
  for (int v = 0; v < h; ++v) {
    const uint8_t* row = bgr.ptr<uint8_t>(by0 + v) + 3 * bx0;
    uint64_t others = 0;
    for (int x = 0; x < w; ++x) {
      const uint8_t* p = row + 3 * x;
      const int mx = std::max({p[0], p[1], p[2]}), chroma = mx - std::min({p[0], p[1], p[2]});
      float o = 0.0f;
      if (chroma >= kRingMinChroma) {
        const int colour = ColourOf(p[0], p[1], p[2], mx, chroma);
        const bool mine = colour == own && ((near[v] >> x) & 1);
        if (mine) {
          o = PixelWeight(mx, chroma);
          m.w += o, m.wx += o * x, m.wy += o * v, m.wxx += o * x * x, m.wyy += o * v * v, m.wxy += o * x * v;
        } else if (colour >= 0 && (colour == own || chroma >= min_chroma)) {
          others |= uint64_t{1} << x;
        }
      }
      observed[v * kMaxFitBox + x] = o;
    }
    other[v] = others;
  }
  if (m.w <= 0) return false;
  // Radius prior from the spread along the major axis: a disc cut by a chord
  // up to its centre keeps the variance r^2 / 4 along the chord.
  const double r_prior = std::round(2048.0 * std::sqrt(ShapeOf(m).major)) / 1024.0;
  // The pixels the fit reads: inside the blob's box plus the margin, and not
  // within kHiddenPx of another bead's pixel, where this bead may be hidden
  // or its colour mixed with the other's.
  // Structure of arrays, padded to whole groups of kLanes with pixels that
  // weigh nothing, so that the loop below runs branch-free in lanes.
  alignas(32) float px[kMaxFitBox * kMaxFitBox + kLanes], py[kMaxFitBox * kMaxFitBox + kLanes];
  alignas(32) float po[kMaxFitBox * kMaxFitBox + kLanes], pw[kMaxFitBox * kMaxFitBox + kLanes];
  DilateRows(other, h, in_box, hidden);
  int count = 0;
  for (int v = 0; v < h; ++v) {
    if (by0 + v < y0 - kFitMarginPx || by0 + v > y1 + kFitMarginPx) continue;
    for (int x = 0; x < w; ++x) {
      if (bx0 + x < x0 - kFitMarginPx || bx0 + x > x1 + kFitMarginPx || ((hidden[v] >> x) & 1)) continue;
      px[count] = static_cast<float>(x), py[count] = static_cast<float>(v);
      po[count] = observed[v * kMaxFitBox + x], pw[count] = 1.0f;
      ++count;
    }
  }
  for (; count % kLanes != 0; ++count) px[count] = py[count] = po[count] = pw[count] = 0.0f;
  // Gauss-Newton on the disc's centre and radius: the model coverage of a
  // pixel at distance d from the centre is clamp(r - d + 1/2, 0, 1) (a 1-px
  // edge ramp), the residual model - observed, plus kFitRadiusPrior (r -
  // r_prior) as a weak prior that keeps a deeply hidden disc's radius from
  // collapsing. Only pixels on the ramp have a gradient.
  // The start, and the prior, on a 1/1024-px grid: ROI mode can sum the
  // same centroid in another order (a rim pixel in the blob or in its ring),
  // and the fit must not carry that last-bit difference on.
  const auto grid = [](double v) { return std::round(v * 1024.0) / 1024.0; };
  double cx = grid(centre->x()) - bx0, cy = grid(centre->y()) - by0, r = grid(r_prior);
  for (int iteration = 0; iteration < kFitIterations; ++iteration) {
    // Per-lane sums of the normal equations: xx, xy, xr, yy, yr, rr, x, y, r.
    Lanes sums[9] = {};
    const Lanes zero = {}, one = zero + 1.0f, tiny = zero + 1e-3f;
    const float fcx = static_cast<float>(cx), fcy = static_cast<float>(cy), fr = static_cast<float>(r) + 0.5f;
    for (int i = 0; i < count; i += kLanes) {
      Lanes x, y, o, weight;
      std::memcpy(&x, px + i, sizeof(Lanes)), std::memcpy(&y, py + i, sizeof(Lanes));
      std::memcpy(&o, po + i, sizeof(Lanes)), std::memcpy(&weight, pw + i, sizeof(Lanes));
      const Lanes dx = x - fcx, dy = y - fcy;
      const Lanes d = Sqrt(dx * dx + dy * dy);
      const Lanes u = fr - d;
      const Lanes on = ((u > zero) & (u < one)) ? weight : zero;
      const Lanes inv = on / (d > tiny ? d : tiny);
      const Lanes jx = dx * inv, jy = dy * inv, e = (u - o) * on;
      sums[0] += jx * jx, sums[1] += jx * jy, sums[2] += jx, sums[3] += jy * jy, sums[4] += jy;
      sums[5] += on, sums[6] += jx * e, sums[7] += jy * e, sums[8] += e;
    }
    double t[9];
    for (int k = 0; k < 9; ++k) {
      t[k] = 0.0;
      for (int l = 0; l < kLanes; ++l) t[k] += sums[k][l];
    }
    Eigen::Matrix3d normal;
    normal << t[0], t[1], t[2], t[1], t[3], t[4], t[2], t[4], t[5] + kFitRadiusPrior;
    const Eigen::Vector3d gradient(t[6], t[7], t[8] + kFitRadiusPrior * (r - r_prior));
    const Eigen::Vector3d step = normal.ldlt().solve(-gradient);
    if (!step.allFinite()) return false;
    cx += std::clamp(step(0), -kFitStepPx, kFitStepPx);
    cy += std::clamp(step(1), -kFitStepPx, kFitStepPx);
    r += std::clamp(step(2), -kFitStepPx, kFitStepPx);
    if (step.squaredNorm() < kFitConvergedPx * kFitConvergedPx) break;
  }
  const Eigen::Vector2d fitted(cx + bx0, cy + by0);
  if (!(r > 0.5) || !((fitted - *centre).norm() <= kMaxFitShiftPx)) return false;
  *centre = fitted;
  return true;
}

void BeadDetector::Refine(const cv::Mat& bgr, const void* runs, int root, BeadDetection* d) const {
  Eigen::Vector2d centre;
  bool touching = false;
  if (RefineCentre(bgr, runs, root, &centre, &touching)) d->centre_px = centre;
  // Only a blob with another colour within 2 px can have lost a side to it.
  if (touching && options_.fit_touching) FitTouchingDisc(bgr, runs, root, &d->centre_px);
  if (touching) d->confidence *= kTouchingConfidence;
}

std::vector<BeadDetection> BeadDetector::Detect(const cv::Mat& bgr) const {
  FACEWORK_CHECK(bgr.type() == CV_8UC3);
  Scratch& scratch = ThreadScratch();
  std::vector<cv::Range>& spans = scratch.spans;
  std::vector<int>& row_begin = scratch.row_begin;
  spans.assign(bgr.rows, cv::Range(0, bgr.cols));
  row_begin.resize(bgr.rows + 1);
  for (int y = 0; y <= bgr.rows; ++y) row_begin[y] = y;
  std::vector<BeadDetection> out;
  DetectInSpans(bgr, spans.data(), row_begin.data(), &out);
  return out;
}

std::vector<BeadDetection> BeadDetector::DetectInRois(const cv::Mat& bgr, const std::vector<cv::Rect>& rois) const {
  FACEWORK_CHECK(bgr.type() == CV_8UC3);
  // The union of the windows as sorted, disjoint spans per row, so that each
  // pixel is scanned once and a bead inside overlapping windows is one blob.
  // The windows, clipped and sorted by left edge once (a counting sort: the
  // order of windows with the same left edge does not change the union), are
  // bucketed by row (a stable counting sort, so each row's pieces come
  // sorted) and each row's pieces merged. No full-frame pass, no allocation
  // once the thread's buffers have grown.
  Scratch& scratch = ThreadScratch();
  std::vector<cv::Rect>& clipped = scratch.rois;
  std::vector<cv::Rect>& sorted = scratch.sorted_rois;
  std::vector<int>& column_begin = scratch.column_begin;
  std::vector<int>& row_begin = scratch.row_begin;
  std::vector<cv::Range>& pieces = scratch.pieces;
  std::vector<cv::Range>& spans = scratch.spans;
  const cv::Rect image(0, 0, bgr.cols, bgr.rows);
  clipped.clear();
  for (const cv::Rect& r : rois) {
    const cv::Rect c = r & image;
    if (!c.empty()) clipped.push_back(c);
  }
  std::vector<BeadDetection> out;
  if (clipped.empty()) return out;
  column_begin.assign(bgr.cols + 1, 0);
  for (const cv::Rect& c : clipped) column_begin[c.x + 1]++;
  for (int x = 0; x < bgr.cols; ++x) column_begin[x + 1] += column_begin[x];
  sorted.resize(clipped.size());
  for (const cv::Rect& c : clipped) sorted[column_begin[c.x]++] = c;
  // Pieces per row, as differences, then as counts, then as bucket starts.
  row_begin.assign(bgr.rows + 1, 0);
  for (const cv::Rect& c : sorted) {
    row_begin[c.y]++;
    if (c.y + c.height < bgr.rows) row_begin[c.y + c.height]--;
  }
  int active = 0, total = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    active += row_begin[y];
    row_begin[y] = total;
    total += active;
  }
  row_begin[bgr.rows] = total;
  pieces.resize(total);
  std::vector<int>& fill = scratch.roi_count;
  fill.assign(row_begin.begin(), row_begin.end() - 1);
  for (const cv::Rect& c : sorted) {
    for (int y = c.y; y < c.y + c.height; ++y) pieces[fill[y]++] = cv::Range(c.x, c.x + c.width);
  }
  // Merge each row's pieces into disjoint spans, in place of the bucket
  // starts (a row's spans never outnumber its pieces).
  spans.clear();
  int piece = 0;
  for (int y = 0; y < bgr.rows; ++y) {
    const int piece_end = row_begin[y + 1];
    row_begin[y] = static_cast<int>(spans.size());
    if (piece < piece_end) {
      spans.push_back(pieces[piece]);
      for (++piece; piece < piece_end; ++piece) {
        const cv::Range& p = pieces[piece];
        if (p.start <= spans.back().end) {
          spans.back().end = std::max(spans.back().end, p.end);
        } else {
          spans.push_back(p);
        }
      }
    }
  }
  row_begin[bgr.rows] = static_cast<int>(spans.size());
  DetectInSpans(bgr, spans.data(), row_begin.data(), &out);
  return out;
}

}  // namespace facework
