#include "capture/board_detector.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <optional>

#include <Eigen/Dense>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <opencv2/imgproc.hpp>

#include "capture/board.h"

namespace facework {
namespace {

// Pixels closer than this to an edge other than the corner's own two see
// that edge's gradient: half a pixel of box antialiasing plus the Sobel
// kernel's reach of one pixel, and half a pixel to spare. The symmetry fit's
// grey levels, bilinear, reach one pixel: clear too; its Jacobian (bilinear
// Sobel) can see another edge on the cross's last pixel, which slows the
// Gauss-Newton steps there but does not move their fixed point.
constexpr double kEdgeClearancePx = 2.0;
// A refined corner further than this from its interpolated start has
// converged onto something else (a marker corner, a glint).
constexpr double kMaxShiftPx = 2.0;
constexpr int kMaxIterations = 30;
// The error [px] an edge at a pixel axis shares along its whole length, for
// GridLockingCovariance(). It stands for the corners of a view that share it
// too. It was 0.4 px for the gradient constraint (0.3-1 px brought seeds 1-6
// within target); with the symmetry refinement 0.1, 0.2 and 0.4 px give the
// nine calibration sessions' worst principal points within 0.03 px of each
// other, and 0.1 px the corners' Mahalanobis norms nearest a Gaussian's and
// the honestest intrinsic deviations (docs/RESULTS.md).
constexpr double kGridLockingPx = 0.1;

Eigen::Vector2d Apply(const Eigen::Matrix3d& h, const Eigen::Vector2d& p) {
  const Eigen::Vector3d q = h * p.homogeneous();
  return q.hnormalized();
}

// The homography image_from_board (board plane [m] -> pixels) fitted to the
// board points near `centre_in_board` (within `radius_m`), or to all of them
// when too few are near. Empty when the points cannot fix one.
std::optional<Eigen::Matrix3d> LocalHomography(const std::vector<Eigen::Vector2d>& in_board,
                                               const std::vector<Eigen::Vector2d>& in_image,
                                               const Eigen::Vector2d& centre_in_board, double radius_m) {
  for (const double radius : {radius_m, std::numeric_limits<double>::infinity()}) {
    std::vector<cv::Point2f> src, dst;
    for (size_t i = 0; i < in_board.size(); ++i) {
      if ((in_board[i] - centre_in_board).lpNorm<Eigen::Infinity>() > radius) continue;
      src.emplace_back(static_cast<float>(in_board[i].x()), static_cast<float>(in_board[i].y()));
      dst.emplace_back(static_cast<float>(in_image[i].x()), static_cast<float>(in_image[i].y()));
    }
    if (src.size() < 6) continue;
    const cv::Mat h = cv::findHomography(src, dst, 0);
    if (h.empty() || !cv::checkRange(h)) continue;
    Eigen::Matrix3d out;
    cv::cv2eigen(h, out);
    return out;
  }
  return std::nullopt;
}

// The covariance [px^2] of a corner's error that sigma^2 A^-1 misses: the
// error the two edges share along their length where they run close to a
// pixel axis. Along an edge at angle theta to the nearest axis the edge's
// sub-pixel phase advances by sin(theta) per pixel, so an edge of length L px
// passes through L sin(theta) phases, and the phase-dependent error of the
// gradient constraints on a sampled edge (pixel locking) averages out over
// them. An edge within a few degrees of an axis keeps one phase: its pixels err
// alike and agree with each other, so their scatter, and with it sigma^2 A^-1,
// is smallest where the error is largest; and the phase moves slowly from
// corner to corner, so a view's corners err together. Edge e gets the variance
// (kGridLockingPx / (1 + L_e sin theta_e))^2 along its normal n_e; the corner,
// where the edges meet, N^-1 diag(variances) N^-T with N = [n_u n_v]^T.
// `directions` holds the edges' image directions, `lengths_px` their lengths.
Eigen::Matrix2d GridLockingCovariance(const Eigen::Matrix2d& directions, const Eigen::Vector2d& lengths_px) {
  Eigen::Matrix2d normals;
  Eigen::Vector2d variances;
  for (int e = 0; e < 2; ++e) {
    const Eigen::Vector2d along = directions.col(e).normalized();
    normals.row(e) = Eigen::Vector2d(-along.y(), along.x()).transpose();
    const double sin_theta = std::min(std::abs(along.x()), std::abs(along.y()));
    variances[e] = std::pow(kGridLockingPx / (1.0 + lengths_px[e] * sin_theta), 2);
  }
  const Eigen::Matrix2d inverse = normals.inverse();
  return inverse * variances.asDiagonal() * inverse.transpose();
}

// The region a ChArUco corner's refinement reads, for the corner placed at
// image point p: the image points whose point on the board (through the local
// homography, shifted so that the corner lands on p) lies in a cross around
// the corner that holds only the corner's two edges, the strips of half-width
// `clear_m` along both edges out to `arm_m`, less kEdgeClearancePx in the
// image; and, of those, the ones whose mirror 2p - q is in it too. An
// X-junction is point-symmetric about its centre whatever the tone curve and
// blur, so a symmetric region keeps both refinements below unbiased even where
// the edges' profiles are not (a gamma-encoded image), and perspective's
// unequal arms cannot tip them.
class CornerCross {
 public:
  // Empty when the cross folds (the homography reverses there) or holds no
  // strip at all once the clearance is taken off.
  static std::optional<CornerCross> At(const Eigen::Matrix3d& image_from_board, const Eigen::Vector2d& corner_in_board,
                                       const Eigen::Vector2d& p, double clear_m, double arm_m) {
    CornerCross cross;
    cross.p_ = p;
    cross.corner_ = corner_in_board;
    Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
    shift.block<2, 1>(0, 2) = p - Apply(image_from_board, corner_in_board);
    const Eigen::Matrix3d h = shift * image_from_board;
    cross.board_from_image_ = h.inverse();
    // The homography's Jacobian at the corner [px/m], for the clearances in
    // board units: a step du moves a pixel |det J| / |J_v| px away from the
    // lines u = const.
    const Eigen::Vector3d c = h * corner_in_board.homogeneous();
    Eigen::Matrix<double, 2, 3> j;
    j.row(0) = (h.row(0) - c.x() / c.z() * h.row(2)) / c.z();
    j.row(1) = (h.row(1) - c.y() / c.z() * h.row(2)) / c.z();
    const double det = std::abs(j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0));
    if (!(det > 0)) return std::nullopt;
    const double margin_u = kEdgeClearancePx * j.col(1).norm() / det;
    const double margin_v = kEdgeClearancePx * j.col(0).norm() / det;
    cross.strip_u_ = clear_m - margin_u, cross.strip_v_ = clear_m - margin_v;
    cross.reach_u_ = arm_m - margin_u, cross.reach_v_ = arm_m - margin_v;
    if (cross.strip_u_ <= 0 || cross.strip_v_ <= 0) return std::nullopt;
    cross.px_per_m_u_ = det / j.col(1).norm(), cross.px_per_m_v_ = det / j.col(0).norm();
    cross.edge_directions_ = j.leftCols<2>();
    cross.edge_lengths_px_ = Eigen::Vector2d(2 * cross.reach_u_ * j.col(0).norm(), 2 * cross.reach_v_ * j.col(1).norm());
    // Along each image axis, the cross's reach from p on its shorter side
    // (the symmetric region reaches no further), from its outer corners.
    Eigen::Vector2d reach_plus = Eigen::Vector2d::Zero(), reach_minus = Eigen::Vector2d::Zero();
    for (const Eigen::Vector2d& d :
         {Eigen::Vector2d(cross.reach_u_, cross.strip_v_), Eigen::Vector2d(cross.reach_u_, -cross.strip_v_),
          Eigen::Vector2d(-cross.reach_u_, cross.strip_v_), Eigen::Vector2d(-cross.reach_u_, -cross.strip_v_),
          Eigen::Vector2d(cross.strip_u_, cross.reach_v_), Eigen::Vector2d(-cross.strip_u_, cross.reach_v_),
          Eigen::Vector2d(cross.strip_u_, -cross.reach_v_), Eigen::Vector2d(-cross.strip_u_, -cross.reach_v_)}) {
      const Eigen::Vector3d q = h * (corner_in_board + d).homogeneous();
      if (!(q.z() > 0)) return std::nullopt;
      const Eigen::Vector2d offset = q.hnormalized() - p;
      reach_plus = reach_plus.cwiseMax(offset);
      reach_minus = reach_minus.cwiseMax(-offset);
    }
    cross.half_extent_px_ = reach_plus.cwiseMin(reach_minus);
    return cross;
  }

  // 1 where q and its mirror are inside the cross, falling to 0 over the last
  // pixel before its edge.
  double SymmetricWeight(const Eigen::Vector2d& q) const {
    return std::min(Weight(Apply(board_from_image_, q) - corner_),
                    Weight(Apply(board_from_image_, 2 * p_ - q) - corner_));
  }
  // Every point q with SymmetricWeight(q) > 0 lies within this of p along
  // each image axis (x, y).
  const Eigen::Vector2d& half_extent_px() const { return half_extent_px_; }
  // Whether that box stays `margin_px` inside an image of this size.
  bool Inside(const cv::Mat& image, double margin_px) const {
    const Eigen::Vector2d low = p_ - half_extent_px_, high = p_ + half_extent_px_;
    return low.x() >= margin_px && low.y() >= margin_px && high.x() <= image.cols - 1 - margin_px &&
           high.y() <= image.rows - 1 - margin_px;
  }
  Eigen::Matrix2d GridLocking() const { return GridLockingCovariance(edge_directions_, edge_lengths_px_); }

 private:
  double Weight(const Eigen::Vector2d& d) const {
    const double along_u =
        std::min((strip_v_ - std::abs(d.y())) * px_per_m_v_, (reach_u_ - std::abs(d.x())) * px_per_m_u_);
    const double along_v =
        std::min((strip_u_ - std::abs(d.x())) * px_per_m_u_, (reach_v_ - std::abs(d.y())) * px_per_m_v_);
    return std::clamp(std::max(along_u, along_v), 0.0, 1.0);
  }

  Eigen::Vector2d p_, corner_;
  Eigen::Matrix3d board_from_image_;
  double strip_u_ = 0, strip_v_ = 0, reach_u_ = 0, reach_v_ = 0, px_per_m_u_ = 0, px_per_m_v_ = 0;
  Eigen::Vector2d half_extent_px_ = Eigen::Vector2d::Zero();
  Eigen::Matrix2d edge_directions_;
  Eigen::Vector2d edge_lengths_px_;
};

// Both edges must be seen: the smaller eigenvalue of the normal matrix is the
// information across the weaker one.
bool SeesBothEdges(const Eigen::Matrix2d& normal) {
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(normal);
  return eigen.eigenvalues()[0] > 1e-3 * eigen.eigenvalues()[1];
}

// Brings an interpolated ChArUco corner (about half a pixel off) to within a
// few hundredths of a pixel, as the start of RefineBySymmetry(), with the
// gradient constraint of Förstner & Gülch (1987), the one cv::cornerSubPix
// solves: at every pixel q near the corner p the grey gradient g(q) is
// perpendicular to q - p, so
//   p = (sum g g^T)^-1 sum g g^T q,
// summed over the CornerCross at p (cornerSubPix's fixed square window reaches
// the markers' edges, 3 mm from the corner on the default board, on small or
// oblique boards and is pulled towards them). Its error is phase-dependent
// (pixel locking: about 0.04 px median, 0.13 px at the 95th percentile on the
// virtual speaker's boards), so it only starts the symmetry refinement.
// Returns nothing when the cross leaves the image, holds too little of either
// edge, or the corner moves more than kMaxShiftPx.
std::optional<Eigen::Vector2d> RefineByGradients(const cv::Mat& gx, const cv::Mat& gy,
                                                 const Eigen::Matrix3d& image_from_board,
                                                 const Eigen::Vector2d& corner_in_board,
                                                 const Eigen::Vector2d& start_px, double clear_m, double arm_m) {
  Eigen::Vector2d p = start_px;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const std::optional<CornerCross> cross = CornerCross::At(image_from_board, corner_in_board, p, clear_m, arm_m);
    // Integer pixels from floor(low) to ceil(high): one pixel of margin.
    if (!cross || !cross->Inside(gx, 1.0)) return std::nullopt;
    const int ix0 = static_cast<int>(std::floor(p.x() - cross->half_extent_px().x()));
    const int ix1 = static_cast<int>(std::ceil(p.x() + cross->half_extent_px().x()));
    const int iy0 = static_cast<int>(std::floor(p.y() - cross->half_extent_px().y()));
    const int iy1 = static_cast<int>(std::ceil(p.y() + cross->half_extent_px().y()));
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (int y = iy0; y <= iy1; ++y) {
      const float* row_x = gx.ptr<float>(y);
      const float* row_y = gy.ptr<float>(y);
      for (int x = ix0; x <= ix1; ++x) {
        const Eigen::Vector2d q(x, y);
        const double w = cross->SymmetricWeight(q);
        if (w <= 0) continue;
        const Eigen::Vector2d g(row_x[x], row_y[x]);
        const Eigen::Matrix2d ggt = w * g * g.transpose();
        a += ggt;
        b += ggt * q;
      }
    }
    if (!SeesBothEdges(a)) return std::nullopt;
    const Eigen::Vector2d next = a.ldlt().solve(b);
    if (!next.allFinite() || (next - start_px).norm() > kMaxShiftPx) return std::nullopt;
    const double step = (next - p).norm();
    p = next;
    if (step < 1e-2) break;
  }
  return p;
}

// Bilinear interpolation in a CV_32F image; (x, y) at least one pixel inside.
double Bilinear(const cv::Mat& image, double x, double y) {
  const int ix = static_cast<int>(std::floor(x)), iy = static_cast<int>(std::floor(y));
  const double fx = x - ix, fy = y - iy;
  const float* r0 = image.ptr<float>(iy);
  const float* r1 = image.ptr<float>(iy + 1);
  return (1 - fy) * ((1 - fx) * r0[ix] + fx * r0[ix + 1]) + fy * ((1 - fx) * r1[ix] + fx * r1[ix + 1]);
}

// The lens's bend of a mirror through a corner at pixel p: lens distortion
// curves the board's straight edges, and a curved X-junction is not
// point-symmetric in the image, which pulls the symmetry fit towards the
// edges' concave side (on the virtual speaker's lenses, k1 about -0.09, a
// shrink of the boards by some 30-60 ppm and a rig scale off by 65-200 ppm).
// Straight in the undistorted image, the edges mirror exactly there: the
// mirror of p + d is D(2 U(p) - U(p + d)) with U the lens's undistortion and
// D its distortion, which to second order in d is p - d + c(d), c a quadratic
// form per image axis (the linear terms cancel). c is fitted by central
// differences from six exact mirrors at offsets of h px.
class LensMirror {
 public:
  LensMirror() = default;
  // Empty when the lens gives no finite mirror there, or one bent by more
  // than kMaxBendPx anywhere within `half_extent_px` of p (a lens that folds
  // or a first calibration gone wrong).
  static std::optional<LensMirror> At(const CameraIntrinsics& lens, const Eigen::Vector2d& p,
                                      const Eigen::Vector2d& half_extent_px) {
    const auto undistort = [&](const Eigen::Vector2d& q) {
      double ray[3];
      UnprojectPixel(lens.data(), q.data(), ray);
      return Eigen::Vector2d(ray[0], ray[1]);
    };
    const Eigen::Vector2d centre = undistort(p);
    const auto bend = [&](const Eigen::Vector2d& d) {
      const Eigen::Vector2d m = 2 * centre - undistort(p + d);
      const double point[3] = {m.x(), m.y(), 1.0};
      Eigen::Vector2d pixel;
      ProjectCameraPoint(lens.data(), point, pixel.data());
      return Eigen::Vector2d(pixel - (p - d));
    };
    // c(d) = (d^T A_x d, d^T A_y d): c(h, 0) = h^2 a11, c(0, h) = h^2 a22,
    // c(h, h) = h^2 (a11 + 2 a12 + a22); each averaged with c(-d), which
    // cancels the odd (third-order) part.
    const double h = std::max(1.0, half_extent_px.maxCoeff());
    const auto even = [&](const Eigen::Vector2d& d) { return Eigen::Vector2d(0.5 * (bend(d) + bend(-d)) / (h * h)); };
    const Eigen::Vector2d c1 = even(Eigen::Vector2d(h, 0)), c2 = even(Eigen::Vector2d(0, h));
    const Eigen::Vector2d c12 = 0.5 * (even(Eigen::Vector2d(h, h)) - c1 - c2);
    LensMirror mirror;
    for (int axis = 0; axis < 2; ++axis) mirror.forms_[axis] << c1[axis], c12[axis], c12[axis], c2[axis];
    // |d^T A d| <= |A|_F |d|^2 for each axis.
    const double bound = std::hypot(mirror.forms_[0].norm(), mirror.forms_[1].norm()) * half_extent_px.squaredNorm();
    if (!(bound <= kMaxBendPx)) return std::nullopt;
    return mirror;
  }
  // The mirror of p + d, less p - d.
  Eigen::Vector2d operator()(const Eigen::Vector2d& d) const {
    return Eigen::Vector2d(d.dot(forms_[0] * d), d.dot(forms_[1] * d));
  }
  // A bound on |c(d)| for the samples RefineBySymmetry reads.
  static constexpr double kMaxBendPx = 1.0;

 private:
  Eigen::Matrix2d forms_[2] = {Eigen::Matrix2d::Zero(), Eigen::Matrix2d::Zero()};
};

// The grid of offsets RefineBySymmetry samples [px].
constexpr double kSymmetryStepPx = 0.5;

// Refines a ChArUco corner by its point symmetry (as Schöps et al. 2020
// refine their features): the grey level at p + d equals the one at its
// mirror p - d (bent by the lens when `lens` is given, LensMirror) for every
// offset d in the corner's CornerCross, so p minimises
//   sum_d w(d) (I(p + d) - I(p - d + c(d)))^2
// (Gauss-Newton, the Jacobian from the Sobel gradients). Both samples are
// interpolated, at mirrored sub-pixel phases, so neither side is smoothed
// more than the other, and d runs over half a grid of kSymmetryStepPx (-d
// pairs the same two points, up to the bend): with a 1-px grid every sample
// shares one phase and the error is twice as large. On the virtual speaker's
// boards the corners' median error falls from the gradient constraint's
// 0.042 px to 0.008-0.010 px and their 95th percentile from 0.12-0.17 to
// about 0.03 px (docs/RESULTS.md). The covariance is the fit's,
// s^2 (J^T W J)^-1 times the grid's samples per pixel (neighbouring samples
// interpolate the same pixels, so they count as one), plus
// GridLockingCovariance(). Returns nothing when the cross and its mirrors
// leave the image, the lens bends the mirrors too much, either edge is too
// faint, or the corner ends up more than kMaxShiftPx from `anchor_px` (the
// interpolated corner).
std::optional<Eigen::Vector2d> RefineBySymmetry(const cv::Mat& grey, const cv::Mat& gx, const cv::Mat& gy,
                                                const Eigen::Matrix3d& image_from_board,
                                                const Eigen::Vector2d& corner_in_board,
                                                const Eigen::Vector2d& start_px, const Eigen::Vector2d& anchor_px,
                                                double clear_m, double arm_m, const CameraIntrinsics* lens,
                                                Eigen::Matrix2d* covariance_px2) {
  Eigen::Vector2d p = start_px;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const std::optional<CornerCross> cross = CornerCross::At(image_from_board, corner_in_board, p, clear_m, arm_m);
    // Bilinear reads one pixel beyond a sample; mirrors stray by the bend.
    const double margin_px = 1.0 + (lens ? LensMirror::kMaxBendPx : 0.0);
    if (!cross || !cross->Inside(grey, margin_px)) return std::nullopt;
    LensMirror bend;
    if (lens) {
      const std::optional<LensMirror> through_lens = LensMirror::At(*lens, p, cross->half_extent_px());
      if (!through_lens) return std::nullopt;
      bend = *through_lens;
    }
    const int nx = static_cast<int>(std::floor(cross->half_extent_px().x() / kSymmetryStepPx));
    const int ny = static_cast<int>(std::floor(cross->half_extent_px().y() / kSymmetryStepPx));
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    double sum_r2 = 0, sum_w = 0;
    for (int iy = 0; iy <= ny; ++iy) {
      for (int ix = iy == 0 ? 1 : -nx; ix <= nx; ++ix) {
        const Eigen::Vector2d d(ix * kSymmetryStepPx, iy * kSymmetryStepPx);
        const Eigen::Vector2d q1 = p + d, q2 = p - d + bend(d);
        const double w = cross->SymmetricWeight(q1);
        if (w <= 0) continue;
        const double r = Bilinear(grey, q1.x(), q1.y()) - Bilinear(grey, q2.x(), q2.y());
        // q2 moves with p as p - d does (the bend's change with p is second order).
        const Eigen::Vector2d g(Bilinear(gx, q1.x(), q1.y()) - Bilinear(gx, q2.x(), q2.y()),
                                Bilinear(gy, q1.x(), q1.y()) - Bilinear(gy, q2.x(), q2.y()));
        a += w * g * g.transpose();
        b += w * g * r;
        sum_r2 += w * r * r;
        sum_w += w;
      }
    }
    if (!SeesBothEdges(a) || !(sum_w > 3)) return std::nullopt;
    const Eigen::Vector2d step = -a.ldlt().solve(b);
    const Eigen::Vector2d next = p + step;
    if (!next.allFinite() || (next - anchor_px).norm() > kMaxShiftPx) return std::nullopt;
    p = next;
    if (step.norm() < 1e-3 || iteration + 1 == kMaxIterations) {
      const double samples_per_px = 1.0 / (kSymmetryStepPx * kSymmetryStepPx);
      *covariance_px2 = samples_per_px * sum_r2 / (sum_w - 2) * a.inverse() + cross->GridLocking();
      break;
    }
  }
  return p;
}

}  // namespace

BoardObservation DetectBoard(const cv::Mat& image, const BoardSpec& board, const CameraIntrinsics* lens) {
  BoardObservation obs;
  if (image.empty()) return obs;
  cv::Mat grey;
  if (image.channels() == 3) {
    cv::cvtColor(image, grey, cv::COLOR_BGR2GRAY);
  } else {
    grey = image;
  }
  std::vector<cv::Point2f> corners;
  std::vector<int> ids;
  if (board.type == BoardSpec::Type::kCharuco) {
    const cv::Ptr<cv::aruco::CharucoBoard> charuco = CreateCharucoBoard(board);
    std::vector<int> marker_ids;
    std::vector<std::vector<cv::Point2f>> markers;
    cv::aruco::detectMarkers(grey, charuco->dictionary, markers, marker_ids);
    if (marker_ids.empty()) return obs;
    cv::aruco::interpolateCornersCharuco(markers, marker_ids, grey, charuco, corners, ids);
    if (corners.empty()) return obs;
    // The interpolated corners and the markers' corners, for the local
    // homographies that shape each corner's refinement region.
    std::vector<Eigen::Vector2d> in_board, in_image;
    for (size_t i = 0; i < corners.size(); ++i) {
      const cv::Point3f& b = charuco->chessboardCorners[ids[i]];
      in_board.emplace_back(b.x, b.y);
      in_image.emplace_back(corners[i].x, corners[i].y);
    }
    for (size_t m = 0; m < marker_ids.size(); ++m) {
      const auto it = std::find(charuco->ids.begin(), charuco->ids.end(), marker_ids[m]);
      if (it == charuco->ids.end()) continue;
      const std::vector<cv::Point3f>& object = charuco->objPoints[it - charuco->ids.begin()];
      for (int k = 0; k < 4; ++k) {
        in_board.emplace_back(object[k].x, object[k].y);
        in_image.emplace_back(markers[m][k].x, markers[m][k].y);
      }
    }
    cv::Mat gx, gy;
    cv::Sobel(grey, gx, CV_32F, 1, 0, 3, 1.0 / 8);
    cv::Sobel(grey, gy, CV_32F, 0, 1, 3, 1.0 / 8);
    cv::Mat grey_f;
    grey.convertTo(grey_f, CV_32F);
    const double square = board.square_size_m;
    const double clear = 0.5 * (board.square_size_m - board.marker_size_m);
    for (size_t i = 0; i < corners.size(); ++i) {
      const Eigen::Vector2d corner_in_board = in_board[i];
      Eigen::Matrix2d covariance;
      const std::optional<Eigen::Matrix3d> h = LocalHomography(in_board, in_image, corner_in_board, 1.6 * square);
      if (!h) continue;
      std::optional<Eigen::Vector2d> refined =
          RefineByGradients(gx, gy, *h, corner_in_board, in_image[i], clear, square);
      if (refined) {
        refined = RefineBySymmetry(grey_f, gx, gy, *h, corner_in_board, *refined, in_image[i], clear, square, lens,
                                   &covariance);
      }
      if (!refined) continue;
      obs.corner_ids.push_back(ids[i]);
      obs.corners_px.push_back(*refined);
      obs.corner_covariances_px2.push_back(covariance);
    }
    return obs;
  }
  const cv::Size pattern(board.squares_x - 1, board.squares_y - 1);
  if (!cv::findChessboardCorners(grey, pattern, corners,
                                 cv::CALIB_CB_ADAPTIVE_THRESH | cv::CALIB_CB_NORMALIZE_IMAGE)) {
    return obs;
  }
  for (int i = 0; i < static_cast<int>(corners.size()); ++i) ids.push_back(i);
  // A window well inside a square at any reasonable scale.
  cv::cornerSubPix(grey, corners, cv::Size(5, 5), cv::Size(-1, -1),
                   cv::TermCriteria(cv::TermCriteria::EPS + cv::TermCriteria::COUNT, 60, 1e-3));
  for (size_t i = 0; i < corners.size(); ++i) {
    obs.corner_ids.push_back(ids[i]);
    obs.corners_px.emplace_back(corners[i].x, corners[i].y);
  }
  return obs;
}

}  // namespace facework
