#include "capture/gap_filling.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/parallel.h"
#include "core/point_alignment.h"
#include "core/strings.h"

namespace facework {
namespace {

struct Gap {
  int64_t begin, end;  // invalid frames [begin, end); begin - 1 and end are valid
};

std::vector<Gap> FindGaps(const MarkerSet& set, int marker) {
  std::vector<Gap> gaps;
  const int64_t n = set.num_frames();
  int64_t f = 0;
  while (f < n && !set.IsValid(f, marker)) ++f;  // leading run: not a gap
  while (f < n) {
    while (f < n && set.IsValid(f, marker)) ++f;
    const int64_t begin = f;
    while (f < n && !set.IsValid(f, marker)) ++f;
    if (f < n && f > begin) gaps.push_back({begin, f});
  }
  return gaps;
}

// Natural cubic spline through (t[i], y[i]) evaluated at x (t increasing).
double NaturalSpline(const std::vector<double>& t, const std::vector<double>& y, double x) {
  const int n = static_cast<int>(t.size());
  if (n == 2) return y[0] + (y[1] - y[0]) * (x - t[0]) / (t[1] - t[0]);
  // Second derivatives m: tridiagonal system with m[0] = m[n-1] = 0.
  std::vector<double> h(n - 1), a(n, 0.0), b(n, 1.0), c(n, 0.0), r(n, 0.0);
  for (int i = 0; i + 1 < n; ++i) h[i] = t[i + 1] - t[i];
  for (int i = 1; i + 1 < n; ++i) {
    a[i] = h[i - 1];
    b[i] = 2.0 * (h[i - 1] + h[i]);
    c[i] = h[i];
    r[i] = 6.0 * ((y[i + 1] - y[i]) / h[i] - (y[i] - y[i - 1]) / h[i - 1]);
  }
  for (int i = 1; i < n; ++i) {  // Thomas algorithm
    const double w = a[i] / b[i - 1];
    b[i] -= w * c[i - 1];
    r[i] -= w * r[i - 1];
  }
  std::vector<double> m(n);
  m[n - 1] = r[n - 1] / b[n - 1];
  for (int i = n - 2; i >= 0; --i) m[i] = (r[i] - c[i] * m[i + 1]) / b[i];
  int k = 0;
  while (k + 2 < n && x > t[k + 1]) ++k;
  const double hk = h[k], u = (t[k + 1] - x) / hk, v = (x - t[k]) / hk;
  return u * y[k] + v * y[k + 1] + ((u * u * u - u) * m[k] + (v * v * v - v) * m[k + 1]) * hk * hk / 6.0;
}

}  // namespace

void SplineFillOptions::Check() const {
  if (max_gap_frames < 1) throw Error(StrCat("spline fill: max gap must be >= 1 frame, got ", max_gap_frames));
  if (support_frames < 1) throw Error(StrCat("spline fill: support must be >= 1 frame, got ", support_frames));
}

void RigidFillOptions::Check() const {
  if (max_gap_frames < 1) throw Error(StrCat("rigid fill: max gap must be >= 1 frame, got ", max_gap_frames));
  if (min_donors < 3) throw Error(StrCat("rigid fill: needs >= 3 donors, got ", min_donors));
  if (!(max_rigidity_error_m > 0)) throw Error("rigid fill: the rigidity tolerance must be > 0 m");
}

int64_t FillGapsSpline(const SplineFillOptions& options, MarkerSet* set, const std::vector<int>& markers,
                       JobControl& job) {
  options.Check();
  std::vector<int> which = markers;
  if (which.empty()) {
    which.resize(set->num_markers());
    std::iota(which.begin(), which.end(), 0);
  }
  for (const int m : which) FACEWORK_CHECK(m >= 0 && m < set->num_markers());
  job.Begin("spline fill", static_cast<int64_t>(which.size()));
  // Each marker reads and writes only its own samples (SetFilled touches
  // its channels and its column of the quality matrices).
  std::vector<int64_t> filled(which.size(), 0);
  ParallelFor(0, static_cast<int64_t>(which.size()), ResolveNumThreads(options.num_threads), [&](int64_t i) {
    const int m = which[static_cast<size_t>(i)];
    for (const Gap& gap : FindGaps(*set, m)) {
      if (gap.end - gap.begin > options.max_gap_frames) continue;
      // Support: the valid samples nearest the gap on each side.
      std::vector<int64_t> frames;
      for (int64_t f = gap.begin - 1; f >= 0 && static_cast<int>(frames.size()) < options.support_frames; --f) {
        if (set->IsValid(f, m)) frames.push_back(f);
      }
      std::reverse(frames.begin(), frames.end());
      int after = 0;
      for (int64_t f = gap.end; f < set->num_frames() && after < options.support_frames; ++f) {
        if (set->IsValid(f, m)) {
          frames.push_back(f);
          ++after;
        }
      }
      std::vector<double> t(frames.begin(), frames.end());
      for (int64_t f = gap.begin; f < gap.end; ++f) {
        Eigen::Vector3d x;
        for (int a = 0; a < 3; ++a) {
          std::vector<double> y;
          for (int64_t s : frames) y.push_back(set->positions.value(s, 3 * m + a));
          x[a] = NaturalSpline(t, y, static_cast<double>(f));
        }
        set->SetFilled(f, m, x);
        ++filled[static_cast<size_t>(i)];
      }
    }
    job.Advance();
  });
  int64_t total = 0;
  for (const int64_t n : filled) total += n;
  return total;
}

int64_t FillGapsRigid(const RigidFillOptions& options, const std::vector<int>& body, MarkerSet* set) {
  options.Check();
  int64_t filled = 0;
  const auto measured = [&](int64_t f, int m) { return set->IsValid(f, m) && !set->IsFilled(f, m); };
  for (int target : body) {
    FACEWORK_CHECK(target >= 0 && target < set->num_markers());
    for (const Gap& gap : FindGaps(*set, target)) {
      if (gap.end - gap.begin > options.max_gap_frames) continue;
      for (int64_t f = gap.begin; f < gap.end; ++f) {
        // The nearest reference frame, before or after, with enough donors.
        for (int64_t step = 1; step <= options.max_gap_frames + 1; ++step) {
          bool done = false;
          for (const int64_t r : {f - step, f + step}) {
            if (r < 0 || r >= set->num_frames() || !measured(r, target)) continue;
            std::vector<int> donors;
            for (int d : body) {
              if (d != target && measured(r, d) && set->IsValid(f, d)) donors.push_back(d);
            }
            if (static_cast<int>(donors.size()) < options.min_donors) continue;
            std::vector<Eigen::Vector3d> from, to;
            for (int d : donors) {
              from.push_back(set->Position(r, d));
              to.push_back(set->Position(f, d));
            }
            const std::optional<Rigid3d> motion = FitRigid(from, to);
            if (!motion) continue;
            double worst = 0.0;
            for (size_t k = 0; k < donors.size(); ++k) worst = std::max(worst, (*motion * from[k] - to[k]).norm());
            if (worst > options.max_rigidity_error_m) continue;
            set->SetFilled(f, target, *motion * set->Position(r, target));
            ++filled;
            done = true;
            break;
          }
          if (done) break;
        }
      }
    }
  }
  return filled;
}

int64_t FillGapsPattern(int target, int donor, int max_gap_frames, MarkerSet* set) {
  FACEWORK_CHECK(target >= 0 && target < set->num_markers() && donor >= 0 && donor < set->num_markers());
  if (target == donor) throw Error(StrCat("pattern fill: marker ", set->labels[target], " cannot be its own donor"));
  if (max_gap_frames < 1) throw Error(StrCat("pattern fill: max gap must be >= 1 frame, got ", max_gap_frames));
  int64_t filled = 0;
  for (const Gap& gap : FindGaps(*set, target)) {
    if (gap.end - gap.begin > max_gap_frames) continue;
    bool covered = true;
    for (int64_t f = gap.begin - 1; f <= gap.end && covered; ++f) covered = set->IsValid(f, donor);
    if (!covered) continue;
    const Eigen::Vector3d before = set->Position(gap.begin - 1, target) - set->Position(gap.begin - 1, donor);
    const Eigen::Vector3d after = set->Position(gap.end, target) - set->Position(gap.end, donor);
    const double span = static_cast<double>(gap.end - gap.begin + 1);
    for (int64_t f = gap.begin; f < gap.end; ++f) {
      const double w = static_cast<double>(f - gap.begin + 1) / span;
      set->SetFilled(f, target, set->Position(f, donor) + (1.0 - w) * before + w * after);
      ++filled;
    }
  }
  return filled;
}

}  // namespace facework
