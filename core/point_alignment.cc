#include "core/point_alignment.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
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

void FitWeightedSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                           const std::vector<double>& weights, double* scale, Eigen::Matrix3d* rotation,
                           Eigen::Vector3d* translation, bool with_scale) {
  FACEWORK_CHECK_EQ(src.size(), dst.size());
  FACEWORK_CHECK_EQ(src.size(), weights.size());
  *scale = 1.0;
  *rotation = Eigen::Matrix3d::Identity();
  *translation = Eigen::Vector3d::Zero();
  double total = 0.0;
  Eigen::Vector3d mean_src = Eigen::Vector3d::Zero(), mean_dst = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) {
    FACEWORK_CHECK(weights[i] >= 0.0);
    total += weights[i];
    mean_src += weights[i] * src[i];
    mean_dst += weights[i] * dst[i];
  }
  if (src.size() < 3 || !(total > 0.0)) return;
  mean_src /= total;
  mean_dst /= total;
  Eigen::Matrix3d cross = Eigen::Matrix3d::Zero();
  double spread = 0.0;
  for (size_t i = 0; i < src.size(); ++i) {
    cross += weights[i] * (dst[i] - mean_dst) * (src[i] - mean_src).transpose();
    spread += weights[i] * (src[i] - mean_src).squaredNorm();
  }
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(cross / total, Eigen::ComputeFullU | Eigen::ComputeFullV);
  if (svd.rank() < 2 || !(spread > 0.0)) return;
  Eigen::Vector3d sign = Eigen::Vector3d::Ones();
  if ((svd.matrixU() * svd.matrixV().transpose()).determinant() < 0) sign.z() = -1.0;
  const Eigen::Matrix3d r = svd.matrixU() * sign.asDiagonal() * svd.matrixV().transpose();
  const double s = with_scale ? svd.singularValues().dot(sign) / (spread / total) : 1.0;
  if (!r.allFinite() || !(s > 0) || !std::isfinite(s)) return;
  *scale = s;
  *rotation = r;
  *translation = mean_dst - s * r * mean_src;
}

std::optional<Rigid3d> FitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst) {
  const std::optional<Eigen::Matrix4d> t = Umeyama(src, dst, false);
  if (!t) return std::nullopt;
  return Rigid3d(Eigen::Quaterniond(Eigen::Matrix3d(t->topLeftCorner<3, 3>())).normalized(), t->topRightCorner<3, 1>());
}

}  // namespace facework
