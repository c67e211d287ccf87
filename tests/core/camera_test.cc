#include "core/camera.h"

#include <ceres/jet.h>
#include <gtest/gtest.h>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>

#include "core/random.h"

namespace facework {
namespace {

Camera TestCamera(double k1, double k2, double p1, double p2, double k3) {
  Camera camera;
  camera.id = "cam0";
  camera.width = 640;
  camera.height = 480;
  camera.intrinsics = CameraIntrinsics(1105.3, 1103.1, 322.7, 236.4, k1, k2, p1, p2, k3);
  camera.world_from_camera = Rigid3d::FromAngleAxis(Eigen::Vector3d(0.1, -0.4, 0.05), Eigen::Vector3d(0.2, 0.05, 0.45));
  return camera;
}

// Points in front of the camera that land in (or just around) the image.
std::vector<Eigen::Vector3d> PointsInView(const Camera& camera, int n, uint64_t seed) {
  Rng rng(seed);
  std::vector<Eigen::Vector3d> points;
  while (static_cast<int>(points.size()) < n) {
    const Eigen::Vector3d in_camera(rng.Uniform(-0.18, 0.18), rng.Uniform(-0.14, 0.14), rng.Uniform(0.3, 0.7));
    const Eigen::Vector3d ray = in_camera / in_camera.z();
    if (ray.head<2>().norm() > 0.45) continue;
    points.push_back(camera.world_from_camera * in_camera);
  }
  return points;
}

TEST(Camera, MatchesOpenCvProjectPoints) {
  const double distortions[][5] = {{0, 0, 0, 0, 0},
                                   {-0.15, 0.08, 0, 0, 0},
                                   {-0.12, 0.1, 6e-4, -4e-4, 0},
                                   {0.05, -0.2, -8e-4, 7e-4, 0.3}};
  for (const auto& d : distortions) {
    const Camera camera = TestCamera(d[0], d[1], d[2], d[3], d[4]);
    const std::vector<Eigen::Vector3d> points = PointsInView(camera, 500, 7);
    std::vector<cv::Point3d> object;
    for (const auto& p : points) object.emplace_back(p.x(), p.y(), p.z());
    const Rigid3d camera_from_world = camera.CameraFromWorld();
    cv::Mat r, rvec, tvec, k, dist;
    cv::eigen2cv(Eigen::Matrix3d(camera_from_world.rotation.toRotationMatrix()), r);
    cv::Rodrigues(r, rvec);
    cv::eigen2cv(Eigen::Vector3d(camera_from_world.translation), tvec);
    cv::eigen2cv(camera.intrinsics.K(), k);
    dist = (cv::Mat_<double>(1, 5) << d[0], d[1], d[2], d[3], d[4]);
    std::vector<cv::Point2d> expected;
    cv::projectPoints(object, rvec, tvec, k, dist, expected);
    for (size_t i = 0; i < points.size(); ++i) {
      const std::optional<Eigen::Vector2d> px = camera.Project(points[i]);
      ASSERT_TRUE(px);
      EXPECT_NEAR(px->x(), expected[i].x, 1e-9);
      EXPECT_NEAR(px->y(), expected[i].y, 1e-9);
    }
  }
}

TEST(Camera, UnprojectInvertsProject) {
  const Camera camera = TestCamera(-0.16, 0.12, 5e-4, -3e-4, 0.0);
  for (const Eigen::Vector3d& p : PointsInView(camera, 300, 11)) {
    const Eigen::Vector2d px = *camera.Project(p);
    const Eigen::Vector3d ray = camera.Unproject(px);
    const Eigen::Vector3d in_camera = camera.CameraFromWorld() * p;
    EXPECT_NEAR(ray.x(), in_camera.x() / in_camera.z(), 1e-12);
    EXPECT_NEAR(ray.y(), in_camera.y() / in_camera.z(), 1e-12);
    const Eigen::Vector3d direction = camera.RayDirectionInWorld(px);
    EXPECT_NEAR(direction.dot((p - camera.Centre()).normalized()), 1.0, 1e-12);
  }
}

TEST(Camera, BehindCamera) {
  const Camera camera = TestCamera(0, 0, 0, 0, 0);
  const Eigen::Vector3d behind = camera.world_from_camera * Eigen::Vector3d(0.0, 0.0, -0.5);
  EXPECT_FALSE(camera.Project(behind));
  EXPECT_TRUE(camera.InImage(Eigen::Vector2d(0, 0)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(639.6, 10)));
  EXPECT_FALSE(camera.InImage(Eigen::Vector2d(5, 5), 10.0));
}

// The templated projection differentiates correctly with Ceres Jets.
TEST(Camera, JetDerivativesMatchFiniteDifferences) {
  using Jet = ceres::Jet<double, 3>;
  const Camera camera = TestCamera(-0.15, 0.09, 4e-4, -2e-4, 0.0);
  const Eigen::Vector3d x(0.05, -0.03, 0.5);
  Jet params[CameraIntrinsics::kNumParams];
  for (int i = 0; i < CameraIntrinsics::kNumParams; ++i) params[i] = Jet(camera.intrinsics.params[i]);
  Jet point[3];
  for (int i = 0; i < 3; ++i) point[i] = Jet(x[i], i);
  Jet pixel[2];
  ASSERT_TRUE(ProjectCameraPoint(params, point, pixel));
  const double h = 1e-7;
  for (int i = 0; i < 3; ++i) {
    Eigen::Vector3d a = x, b = x;
    a[i] += h;
    b[i] -= h;
    const Eigen::Vector2d pa = *camera.ProjectFromCamera(a), pb = *camera.ProjectFromCamera(b);
    const Eigen::Vector2d numeric = (pa - pb) / (2 * h);
    EXPECT_NEAR(pixel[0].v[i], numeric.x(), 1e-4 * std::max(1.0, std::abs(numeric.x())));
    EXPECT_NEAR(pixel[1].v[i], numeric.y(), 1e-4 * std::max(1.0, std::abs(numeric.y())));
  }
  // And through the undistortion, back to the same ray.
  Jet ray[3];
  UnprojectPixel(params, pixel, ray);
  EXPECT_NEAR(ray[0].a, x.x() / x.z(), 1e-12);
  EXPECT_NEAR(ray[0].v[0], 1.0 / x.z(), 1e-9);
}

TEST(Rigid3d, RoundTrip) {
  const Rigid3d a = Rigid3d::FromAngleAxis(Eigen::Vector3d(0.3, -0.2, 0.9), Eigen::Vector3d(1, 2, 3));
  const Eigen::Vector3d x(0.1, -0.5, 2.0);
  EXPECT_NEAR((a.Inverse() * (a * x) - x).norm(), 0.0, 1e-14);
  EXPECT_NEAR(RotationErrorRad(a * a.Inverse(), Rigid3d()), 0.0, 1e-7);
  // Composition order: (a * b) x = a (b x).
  const Rigid3d b = Rigid3d::FromAngleAxis(Eigen::Vector3d(-0.7, 0.1, 0.2), Eigen::Vector3d(-1, 0.5, 4));
  EXPECT_NEAR(((a * b) * x - a * (b * x)).norm(), 0.0, 1e-13);
  EXPECT_GT(((a * b) * x - b * (a * x)).norm(), 1e-3);
  EXPECT_NEAR((a.ToMatrix() * x.homogeneous() - a * x).norm(), 0.0, 1e-14);
}

}  // namespace
}  // namespace facework
