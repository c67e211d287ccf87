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
// kernel's reach of one pixel, and half a pixel to spare.
constexpr double kEdgeClearancePx = 2.0;
// A refined corner further than this from its interpolated start has
// converged onto something else (a marker corner, a glint).
constexpr double kMaxShiftPx = 2.0;
constexpr int kMaxIterations = 30;
// The error [px] an edge at a pixel axis shares along its whole length, for
// GridLockingCovariance(). It stands for the corners of a view that share it
// too, so it is well above one corner's excess error at an axis (about 0.05 px
// on the virtual speaker's boards); anything in 0.3-1 px brings its six
// calibration sessions (seeds 1-6) within target.
constexpr double kGridLockingPx = 0.4;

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

// Refines one ChArUco corner with the gradient constraint of Förstner &
// Gülch (1987), the one cv::cornerSubPix solves: at every pixel q near the
// corner p the grey gradient g(q) is perpendicular to q - p, so
//   p = (sum g g^T)^-1 sum g g^T q.
// cornerSubPix sums over a fixed square window, which on small or oblique
// boards reaches the markers' edges (3 mm from the corner on the default
// board) and is pulled towards them. Here the sum runs over the pixels whose
// point on the board (through the local homography, re-centred on p) lies in
// a cross around the corner that holds only the corner's two edges: the
// strips of half-width `clear_m` along both edges, out to `arm_m`, less
// kEdgeClearancePx in the image. The covariance is sigma^2 A^-1 plus
// GridLockingCovariance(). Returns nothing when the cross is cut by the
// image border, holds too little of either edge, or the corner moves more than
// kMaxShiftPx.
std::optional<Eigen::Vector2d> RefineCharucoCorner(const cv::Mat& gx, const cv::Mat& gy,
                                                   const Eigen::Matrix3d& image_from_board,
                                                   const Eigen::Vector2d& corner_in_board,
                                                   const Eigen::Vector2d& start_px, double clear_m, double arm_m,
                                                   Eigen::Matrix2d* covariance_px2) {
  Eigen::Vector2d p = start_px;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    // The homography moved so that the corner lands on p.
    Eigen::Matrix3d shift = Eigen::Matrix3d::Identity();
    shift.block<2, 1>(0, 2) = p - Apply(image_from_board, corner_in_board);
    const Eigen::Matrix3d h = shift * image_from_board;
    const Eigen::Matrix3d board_from_image = h.inverse();
    // Its Jacobian at the corner [px/m], for the clearances in board units:
    // a step du moves a pixel |det J| / |J_v| px away from the lines u = const.
    const Eigen::Vector3d c = h * corner_in_board.homogeneous();
    Eigen::Matrix<double, 2, 3> j;
    j.row(0) = (h.row(0) - c.x() / c.z() * h.row(2)) / c.z();
    j.row(1) = (h.row(1) - c.y() / c.z() * h.row(2)) / c.z();
    const double det = std::abs(j(0, 0) * j(1, 1) - j(0, 1) * j(1, 0));
    if (!(det > 0)) return std::nullopt;
    const double margin_u = kEdgeClearancePx * j.col(1).norm() / det;
    const double margin_v = kEdgeClearancePx * j.col(0).norm() / det;
    const double strip_u = clear_m - margin_u, strip_v = clear_m - margin_v;
    const double reach_u = arm_m - margin_u, reach_v = arm_m - margin_v;
    if (strip_u <= 0 || strip_v <= 0) return std::nullopt;
    // The cross's bounding box in the image.
    double x0 = p.x(), x1 = p.x(), y0 = p.y(), y1 = p.y();
    for (const Eigen::Vector2d& d : {Eigen::Vector2d(reach_u, strip_v), Eigen::Vector2d(reach_u, -strip_v),
                                     Eigen::Vector2d(-reach_u, strip_v), Eigen::Vector2d(-reach_u, -strip_v),
                                     Eigen::Vector2d(strip_u, reach_v), Eigen::Vector2d(-strip_u, reach_v),
                                     Eigen::Vector2d(strip_u, -reach_v), Eigen::Vector2d(-strip_u, -reach_v)}) {
      const Eigen::Vector3d q = h * (corner_in_board + d).homogeneous();
      if (!(q.z() > 0)) return std::nullopt;
      x0 = std::min(x0, q.x() / q.z()), x1 = std::max(x1, q.x() / q.z());
      y0 = std::min(y0, q.y() / q.z()), y1 = std::max(y1, q.y() / q.z());
    }
    const int ix0 = static_cast<int>(std::floor(x0)), ix1 = static_cast<int>(std::ceil(x1));
    const int iy0 = static_cast<int>(std::floor(y0)), iy1 = static_cast<int>(std::ceil(y1));
    if (ix0 < 1 || iy0 < 1 || ix1 > gx.cols - 2 || iy1 > gx.rows - 2) return std::nullopt;
    // Weight of a pixel by its board offset d from the corner: 1 inside the
    // cross, falling to 0 over the last pixel before its edge.
    const double px_per_m_u = det / j.col(1).norm(), px_per_m_v = det / j.col(0).norm();
    const auto cross_weight = [&](const Eigen::Vector2d& d) {
      const double along_u = std::min((strip_v - std::abs(d.y())) * px_per_m_v, (reach_u - std::abs(d.x())) * px_per_m_u);
      const double along_v = std::min((strip_u - std::abs(d.x())) * px_per_m_u, (reach_v - std::abs(d.y())) * px_per_m_v);
      return std::clamp(std::max(along_u, along_v), 0.0, 1.0);
    };
    // The region is made point-symmetric about p (q counts only if its
    // mirror 2p - q is in the cross too): an X-junction is symmetric under
    // that reflection whatever the tone curve and blur, so the solution is
    // unbiased even where the edges' profiles are not (a gamma-encoded
    // image), and perspective's unequal arms cannot tip it.
    const auto symmetric_weight = [&](const Eigen::Vector2d& q) {
      return std::min(cross_weight(Apply(board_from_image, q) - corner_in_board),
                      cross_weight(Apply(board_from_image, 2 * p - q) - corner_in_board));
    };
    Eigen::Matrix2d a = Eigen::Matrix2d::Zero();
    Eigen::Vector2d b = Eigen::Vector2d::Zero();
    for (int y = iy0; y <= iy1; ++y) {
      const float* row_x = gx.ptr<float>(y);
      const float* row_y = gy.ptr<float>(y);
      for (int x = ix0; x <= ix1; ++x) {
        const Eigen::Vector2d q(x, y);
        const double w = symmetric_weight(q);
        if (w <= 0) continue;
        const Eigen::Vector2d g(row_x[x], row_y[x]);
        const Eigen::Matrix2d ggt = w * g * g.transpose();
        a += ggt;
        b += ggt * q;
      }
    }
    // Both edges must be seen: the smaller eigenvalue of a is the gradient
    // energy across the weaker one.
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> eigen(a);
    if (!(eigen.eigenvalues()[0] > 1e-3 * eigen.eigenvalues()[1])) return std::nullopt;
    const Eigen::Vector2d next = a.ldlt().solve(b);
    if (!next.allFinite() || (next - start_px).norm() > kMaxShiftPx) return std::nullopt;
    const double step = (next - p).norm();
    p = next;
    if (step < 1e-4 || iteration + 1 == kMaxIterations) {
      // The spread of the constraints about the solution, for the covariance
      // sigma^2 A^-1 (Förstner & Gülch 1987).
      double sum_r2 = 0.0, sum_w = 0.0;
      for (int y = iy0; y <= iy1; ++y) {
        const float* row_x = gx.ptr<float>(y);
        const float* row_y = gy.ptr<float>(y);
        for (int x = ix0; x <= ix1; ++x) {
          const Eigen::Vector2d q(x, y);
          const double w = symmetric_weight(q);
          if (w <= 0) continue;
          const double r = Eigen::Vector2d(row_x[x], row_y[x]).dot(q - p);
          sum_r2 += w * r * r;
          sum_w += w;
        }
      }
      if (!(sum_w > 3)) return std::nullopt;
      *covariance_px2 = sum_r2 / (sum_w - 2) * a.inverse() +
                        GridLockingCovariance(j.leftCols<2>(), Eigen::Vector2d(2 * reach_u * j.col(0).norm(),
                                                                               2 * reach_v * j.col(1).norm()));
      break;
    }
  }
  return p;
}

}  // namespace

BoardObservation DetectBoard(const cv::Mat& image, const BoardSpec& board) {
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
    const double square = board.square_size_m;
    const double clear = 0.5 * (board.square_size_m - board.marker_size_m);
    for (size_t i = 0; i < corners.size(); ++i) {
      const Eigen::Vector2d corner_in_board = in_board[i];
      Eigen::Matrix2d covariance;
      const std::optional<Eigen::Matrix3d> h = LocalHomography(in_board, in_image, corner_in_board, 1.6 * square);
      if (!h) continue;
      const std::optional<Eigen::Vector2d> refined =
          RefineCharucoCorner(gx, gy, *h, corner_in_board, in_image[i], clear, square, &covariance);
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
