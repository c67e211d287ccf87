#ifndef FACEWORK_BENCH_ALIGNMENT_H_
#define FACEWORK_BENCH_ALIGNMENT_H_

#include <Eigen/SVD>
#include <vector>

#include "capture/calibration_io.h"
#include "core/rigid3.h"

namespace facework {

// The rigid transform gt_from_est that best maps estimated camera centres
// onto the true ones (Kabsch), so that errors do not depend on the gauge.
inline Rigid3d AlignCentres(const Calibration& est, const Calibration& gt) {
  std::vector<Eigen::Vector3d> a, b;
  for (const CameraCalibration& c : est.cameras) {
    a.push_back(c.camera.Centre());
    b.push_back(gt.Find(c.camera.id)->camera.Centre());
  }
  Eigen::Vector3d ma = Eigen::Vector3d::Zero(), mb = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) {
    ma += a[i] / a.size();
    mb += b[i] / b.size();
  }
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (size_t i = 0; i < a.size(); ++i) h += (a[i] - ma) * (b[i] - mb).transpose();
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  const Eigen::Matrix3d r = svd.matrixV() * d * svd.matrixU().transpose();
  return Rigid3d(Eigen::Quaterniond(r), mb - r * ma);
}

}  // namespace facework

#endif  // FACEWORK_BENCH_ALIGNMENT_H_
