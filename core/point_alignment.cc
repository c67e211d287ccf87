#include "core/point_alignment.h"

#include <Eigen/Geometry>
#include <cmath>

#include "core/error.h"

namespace facework {
namespace {

// Umeyama's 4x4 transform, or nullopt when it cannot be had.
std::optional<Eigen::Matrix4d> Umeyama(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                                       bool with_scale) {
  FACEWORK_CHECK_EQ(src.size(), dst.size());
  if (src.size() < 3) return std::nullopt;
  Eigen::Matrix3Xd a(3, src.size()), b(3, dst.size());
  for (size_t k = 0; k < src.size(); ++k) {
    a.col(k) = src[k];
    b.col(k) = dst[k];
  }
  const Eigen::Matrix4d t = Eigen::umeyama(a, b, with_scale);
  if (!t.allFinite()) return std::nullopt;
  return t;
}

}  // namespace

void FitSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, double* scale,
                   Eigen::Matrix3d* rotation, Eigen::Vector3d* translation, bool with_scale) {
  *scale = 1.0;
  *rotation = Eigen::Matrix3d::Identity();
  *translation = Eigen::Vector3d::Zero();
  const std::optional<Eigen::Matrix4d> t = Umeyama(src, dst, with_scale);
  if (!t) return;
  const Eigen::Matrix3d sr = t->topLeftCorner<3, 3>();
  const double s = std::cbrt(sr.determinant());
  if (!(s > 0)) return;
  *scale = s;
  *rotation = sr / s;
  *translation = t->topRightCorner<3, 1>();
}

std::optional<Rigid3d> FitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst) {
  const std::optional<Eigen::Matrix4d> t = Umeyama(src, dst, false);
  if (!t) return std::nullopt;
  return Rigid3d(Eigen::Quaterniond(Eigen::Matrix3d(t->topLeftCorner<3, 3>())).normalized(), t->topRightCorner<3, 1>());
}

}  // namespace facework
