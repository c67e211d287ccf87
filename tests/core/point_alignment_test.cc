#include "core/point_alignment.h"

#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <random>
#include <vector>

namespace facework {
namespace {

struct Pairs {
  std::vector<Eigen::Vector3d> src, dst;
};

// dst = s R src + t for random points, R about a tilted axis.
Pairs Similar(double s, const Eigen::Matrix3d& r, const Eigen::Vector3d& t, int n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> u(-0.1, 0.1);
  Pairs p;
  for (int i = 0; i < n; ++i) {
    p.src.emplace_back(u(rng), u(rng), u(rng));
    p.dst.push_back(s * r * p.src.back() + t);
  }
  return p;
}

const Eigen::Matrix3d kRotation = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, -1).normalized()).toRotationMatrix();
const Eigen::Vector3d kTranslation(0.02, -0.5, 0.3);

TEST(PointAlignment, WeightedSimilarityRecoversTheTransform) {
  const Pairs p = Similar(1.07, kRotation, kTranslation, 20);
  double s;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  std::vector<double> w(20);
  for (int i = 0; i < 20; ++i) w[i] = 0.1 + i;
  FitWeightedSimilarity(p.src, p.dst, w, &s, &r, &t);
  EXPECT_NEAR(s, 1.07, 1e-12);
  EXPECT_LT((r - kRotation).norm(), 1e-12);
  EXPECT_LT((t - kTranslation).norm(), 1e-12);
  const Pairs rigid = Similar(1.0, kRotation, kTranslation, 20);
  FitWeightedSimilarity(rigid.src, rigid.dst, w, &s, &r, &t, false);  // rigid: the scale is not fitted
  EXPECT_EQ(s, 1.0);
  EXPECT_LT((r - kRotation).norm(), 1e-12);
  EXPECT_LT((t - kTranslation).norm(), 1e-12);
}

// A mirror image is not a rotation: the fit stays a proper rotation.
TEST(PointAlignment, AMirrorGivesAProperRotation) {
  Pairs p = Similar(1.0, Eigen::Matrix3d::Identity(), Eigen::Vector3d::Zero(), 15);
  for (Eigen::Vector3d& x : p.dst) x.x() = -x.x();
  double s;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  FitWeightedSimilarity(p.src, p.dst, std::vector<double>(15, 1.0), &s, &r, &t);
  EXPECT_NEAR(r.determinant(), 1.0, 1e-12);
  EXPECT_LT((r * r.transpose() - Eigen::Matrix3d::Identity()).norm(), 1e-12);
  EXPECT_GT(s, 0.0);
}

TEST(PointAlignment, UnitWeightsGiveTheUnweightedFit) {
  Pairs p = Similar(0.95, kRotation, kTranslation, 30);
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.002);
  for (Eigen::Vector3d& x : p.dst) x += Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
  double s1, s2;
  Eigen::Matrix3d r1, r2;
  Eigen::Vector3d t1, t2;
  FitSimilarity(p.src, p.dst, &s1, &r1, &t1);
  FitWeightedSimilarity(p.src, p.dst, std::vector<double>(30, 1.0), &s2, &r2, &t2);
  EXPECT_NEAR(s1, s2, 1e-10);
  EXPECT_LT((r1 - r2).norm(), 1e-10);
  EXPECT_LT((t1 - t2).norm(), 1e-10);
}

TEST(PointAlignment, AZeroWeightIgnoresAnOutlier) {
  Pairs p = Similar(1.0, kRotation, kTranslation, 12);
  p.dst[4] += Eigen::Vector3d(0.05, 0, 0);
  std::vector<double> w(12, 1.0);
  double s;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  FitWeightedSimilarity(p.src, p.dst, w, &s, &r, &t);
  EXPECT_GT((t - kTranslation).norm(), 1e-4);  // the outlier pulls the unweighted fit
  w[4] = 0.0;
  FitWeightedSimilarity(p.src, p.dst, w, &s, &r, &t);
  EXPECT_LT((t - kTranslation).norm(), 1e-12);
  EXPECT_NEAR(s, 1.0, 1e-12);
}

TEST(PointAlignment, DegenerateInputGivesTheIdentity) {
  // Collinear points (onto a rotated, scaled copy) leave the rotation about
  // the line free.
  const std::vector<Eigen::Vector3d> line = {{0, 0, 0}, {1, 0, 0}, {2, 0, 0}};
  std::vector<Eigen::Vector3d> turned;
  for (const Eigen::Vector3d& x : line) turned.push_back(2.0 * kRotation * x + kTranslation);
  double s;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  FitWeightedSimilarity(line, turned, {1, 1, 1}, &s, &r, &t);
  EXPECT_EQ(s, 1.0);
  EXPECT_TRUE(r.isIdentity());
  EXPECT_TRUE(t.isZero());
  const Pairs p = Similar(1.0, kRotation, kTranslation, 5);
  FitWeightedSimilarity(p.src, p.dst, std::vector<double>(5, 0.0), &s, &r, &t);  // no weight at all
  EXPECT_TRUE(r.isIdentity());
  EXPECT_TRUE(t.isZero());
}

}  // namespace
}  // namespace facework
