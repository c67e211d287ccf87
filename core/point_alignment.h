#ifndef FACEWORK_CORE_POINT_ALIGNMENT_H_
#define FACEWORK_CORE_POINT_ALIGNMENT_H_

#include <Eigen/Core>
#include <optional>
#include <vector>

#include "core/rigid3.h"

namespace facework {

// Least-squares alignment of paired 3-D points (Umeyama 1991; without scale it
// is Kabsch's method), reflections excluded.

// The similarity dst ~ s R src + t; with_scale = false fixes s = 1 (a rigid
// fit). Needs >= 3 non-collinear pairs; otherwise returns the identity with
// scale 1. src and dst must have the same size (InternalError otherwise).
void FitSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst, double* scale,
                   Eigen::Matrix3d* rotation, Eigen::Vector3d* translation, bool with_scale = true);

// The same with a weight per pair (>= 0, not all 0): minimises
// sum_i w_i |s R src_i + t - dst_i|^2 (Umeyama's closed form on the weighted
// centroids and cross-covariance). Unit weights give FitSimilarity's result.
// Degenerate input gives the identity with scale 1, as above.
void FitWeightedSimilarity(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst,
                           const std::vector<double>& weights, double* scale, Eigen::Matrix3d* rotation,
                           Eigen::Vector3d* translation, bool with_scale = true);

// The rigid motion dst ~ R src + t, or nullopt with fewer than 3 pairs or a
// non-finite result.
std::optional<Rigid3d> FitRigid(const std::vector<Eigen::Vector3d>& src, const std::vector<Eigen::Vector3d>& dst);

}  // namespace facework

#endif  // FACEWORK_CORE_POINT_ALIGNMENT_H_
