#ifndef FACEWORK_BENCH_ALIGNMENT_H_
#define FACEWORK_BENCH_ALIGNMENT_H_

#include <optional>
#include <vector>

#include "capture/calibration_io.h"
#include "core/error.h"
#include "core/point_alignment.h"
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
  const std::optional<Rigid3d> gt_from_est = FitRigid(a, b);
  // Two centres leave the rotation about their baseline free.
  if (!gt_from_est) throw Error("alignment: needs at least 3 cameras to align the estimated rig to the truth");
  return *gt_from_est;
}

// The rig's scale error, free of the gauge: the mean over camera pairs of
// the relative error of the baseline between their centres (0 when every
// baseline is right, +1e-4 for a rig 100 ppm too large).
inline double RigScaleError(const Calibration& est, const Calibration& gt) {
  double sum = 0.0;
  int pairs = 0;
  for (size_t a = 0; a < est.cameras.size(); ++a) {
    for (size_t b = a + 1; b < est.cameras.size(); ++b) {
      const Camera& ea = est.cameras[a].camera;
      const Camera& eb = est.cameras[b].camera;
      const double truth = (gt.Find(ea.id)->camera.Centre() - gt.Find(eb.id)->camera.Centre()).norm();
      sum += (ea.Centre() - eb.Centre()).norm() / truth - 1;
      ++pairs;
    }
  }
  return pairs > 0 ? sum / pairs : 0.0;
}

}  // namespace facework

#endif  // FACEWORK_BENCH_ALIGNMENT_H_
