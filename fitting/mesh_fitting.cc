#include "fitting/mesh_fitting.h"

#include <ceres/autodiff_cost_function.h>
#include <ceres/ceres.h>
#include <ceres/manifold.h>
#include <ceres/normal_prior.h>

#include <Eigen/Geometry>
#include <Eigen/SparseCholesky>
#include <algorithm>
#include <cmath>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <set>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/point_alignment.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// Residual of one bead against a fixed surface point p with normal n of the
// generic mesh under the similarity: r = s R (p + h n / s) + t - bead, with
// s = exp(log_scale) and the bead h out of the surface.
struct SimilarityPointError {
  SimilarityPointError(const Eigen::Vector3d& p, const Eigen::Vector3d& n, double h, const Eigen::Vector3d& bead)
      : p_(p), n_(n), h_(h), bead_(bead) {}
  template <typename T>
  bool operator()(const T* log_scale, const T* q, const T* t, T* r) const {
    const Eigen::Map<const Eigen::Quaternion<T>> rotation(q);
    const Eigen::Map<const Eigen::Matrix<T, 3, 1>> translation(t);
    const T s = exp(log_scale[0]);
    Eigen::Map<Eigen::Matrix<T, 3, 1>> res(r);
    res = rotation * (s * p_.cast<T>() + T(h_) * n_.cast<T>()) + translation - bead_.cast<T>();
    return true;
  }
  const Eigen::Vector3d p_, n_;
  const double h_;
  const Eigen::Vector3d bead_;
};

// Residual of an attached bead: sum_i b_i (v_i + d_i) + h n - bead [m].
struct AttachedBeadError {
  AttachedBeadError(const std::array<Eigen::Vector3d, 3>& v, const Eigen::Vector3d& b, const Eigen::Vector3d& offset,
                    const Eigen::Vector3d& bead)
      : target_(bead - offset - b[0] * v[0] - b[1] * v[1] - b[2] * v[2]), b_(b) {}
  template <typename T>
  bool operator()(const T* d0, const T* d1, const T* d2, T* r) const {
    for (int i = 0; i < 3; ++i) r[i] = T(b_[0]) * d0[i] + T(b_[1]) * d1[i] + T(b_[2]) * d2[i] - T(target_[i]);
    return true;
  }
  const Eigen::Vector3d target_, b_;
};

// sqrt(w) (d_v - mean_u d_u) over the vertex and its neighbours.
class OffsetLaplacian : public ceres::CostFunction {
 public:
  OffsetLaplacian(int num_neighbours, double weight) : n_(num_neighbours), w_(std::sqrt(weight)) {
    set_num_residuals(3);
    for (int i = 0; i <= n_; ++i) mutable_parameter_block_sizes()->push_back(3);
  }
  bool Evaluate(double const* const* x, double* r, double** jacobians) const override {
    for (int a = 0; a < 3; ++a) {
      double mean = 0.0;
      for (int i = 1; i <= n_; ++i) mean += x[i][a];
      r[a] = w_ * (x[0][a] - mean / n_);
    }
    if (jacobians == nullptr) return true;
    for (int i = 0; i <= n_; ++i) {
      if (jacobians[i] == nullptr) continue;
      const double c = i == 0 ? w_ : -w_ / n_;
      for (int a = 0; a < 9; ++a) jacobians[i][a] = (a % 4 == 0) ? c : 0.0;
    }
    return true;
  }

 private:
  const int n_;
  const double w_;
};

std::vector<std::vector<int>> Neighbours(const TriangleMesh& mesh) {
  std::vector<std::set<int>> sets(static_cast<size_t>(mesh.num_vertices()));
  for (const auto& t : mesh.triangles) {
    for (int i = 0; i < 3; ++i) {
      sets[static_cast<size_t>(t[i])].insert(t[(i + 1) % 3]);
      sets[static_cast<size_t>(t[i])].insert(t[(i + 2) % 3]);
    }
  }
  std::vector<std::vector<int>> out;
  for (const auto& s : sets) out.emplace_back(s.begin(), s.end());
  return out;
}

void SolveQuietly(ceres::LinearSolverType linear_solver, ceres::Problem* problem) {
  ceres::Solver::Options solver;
  solver.linear_solver_type = linear_solver;
  solver.max_num_iterations = 20;
  solver.logging_type = ceres::SILENT;
  ceres::Solver::Summary summary;
  ceres::Solve(solver, problem, &summary);
}

Eigen::Vector3d AttachedPoint(const TriangleMesh& mesh, const BeadAttachment& a, double radius) {
  return mesh.PointAt(a.triangle, a.barycentric) + radius * mesh.TriangleNormal(a.triangle);
}

// The mesh's outer border: of the edges used by one triangle only (counted
// without their direction, so that a mesh wound inconsistently, as
// CANDIDE-3 is, has no false border), the connected run with the longest
// length. Inner borders (the mouth opening) are left out: a lip bead at the
// opening belongs on its edge.
struct OuterBorder {
  std::set<std::pair<int, int>> edges;  // (lower index, higher index)
  std::set<int> vertices;
};

OuterBorder FindOuterBorder(const TriangleMesh& mesh) {
  std::map<std::pair<int, int>, int> uses;
  for (const auto& t : mesh.triangles) {
    for (int i = 0; i < 3; ++i) uses[{std::min(t[i], t[(i + 1) % 3]), std::max(t[i], t[(i + 1) % 3])}]++;
  }
  std::map<int, std::vector<std::pair<int, int>>> at_vertex;  // border edges at each vertex
  for (const auto& [edge, count] : uses) {
    if (count != 1) continue;
    at_vertex[edge.first].push_back(edge);
    at_vertex[edge.second].push_back(edge);
  }
  OuterBorder best;
  double best_length = -1.0;
  std::set<std::pair<int, int>> seen;
  for (const auto& [start_vertex, start_edges] : at_vertex) {
    for (const auto& start : start_edges) {
      if (seen.count(start)) continue;
      OuterBorder run;
      double length = 0.0;
      std::vector<std::pair<int, int>> stack = {start};
      seen.insert(start);
      while (!stack.empty()) {
        const std::pair<int, int> e = stack.back();
        stack.pop_back();
        run.edges.insert(e);
        run.vertices.insert(e.first);
        run.vertices.insert(e.second);
        length += (mesh.vertices[static_cast<size_t>(e.first)] - mesh.vertices[static_cast<size_t>(e.second)]).norm();
        for (const int v : {e.first, e.second}) {
          for (const auto& next : at_vertex[v]) {
            if (seen.insert(next).second) stack.push_back(next);
          }
        }
      }
      if (length > best_length) best_length = length, best = std::move(run);
    }
  }
  return best;
}

}  // namespace

SurfacePoint ClosestSurfacePoint(const TriangleMesh& mesh, const Eigen::Vector3d& p) {
  SurfacePoint best;
  best.distance = std::numeric_limits<double>::infinity();
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const Eigen::Vector3d& a = mesh.vertices[static_cast<size_t>(mesh.triangles[t][0])];
    const Eigen::Vector3d& b = mesh.vertices[static_cast<size_t>(mesh.triangles[t][1])];
    const Eigen::Vector3d& c = mesh.vertices[static_cast<size_t>(mesh.triangles[t][2])];
    // Ericson's region tests.
    const Eigen::Vector3d ab = b - a, ac = c - a, ap = p - a;
    Eigen::Vector3d bary;
    const double d1 = ab.dot(ap), d2 = ac.dot(ap);
    const Eigen::Vector3d bp = p - b;
    const double d3 = ab.dot(bp), d4 = ac.dot(bp);
    const Eigen::Vector3d cp = p - c;
    const double d5 = ab.dot(cp), d6 = ac.dot(cp);
    const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
    if (d1 <= 0 && d2 <= 0) {
      bary = {1, 0, 0};
    } else if (d3 >= 0 && d4 <= d3) {
      bary = {0, 1, 0};
    } else if (vc <= 0 && d1 >= 0 && d3 <= 0) {
      const double v = d1 / (d1 - d3);
      bary = {1 - v, v, 0};
    } else if (d6 >= 0 && d5 <= d6) {
      bary = {0, 0, 1};
    } else if (vb <= 0 && d2 >= 0 && d6 <= 0) {
      const double w = d2 / (d2 - d6);
      bary = {1 - w, 0, w};
    } else if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
      const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
      bary = {0, 1 - w, w};
    } else {
      const double denom = va + vb + vc;
      if (!(std::abs(denom) > 0)) continue;  // degenerate triangle
      const double v = vb / denom, w = vc / denom;
      bary = {1 - v - w, v, w};
    }
    const Eigen::Vector3d q = bary[0] * a + bary[1] * b + bary[2] * c;
    const double d = (q - p).norm();
    if (d < best.distance) best = {t, bary, q, d};
  }
  return best;
}

void MeshFitOptions::Check() const {
  if (!(bead_radius_m >= 0) || !(max_attachment_m > 0) || !(huber_m > 0)) {
    throw Error("mesh fitting: bead_radius_m must be >= 0, max_attachment_m and huber_m > 0");
  }
  if (!(smoothness >= 0) || !(stiffness > 0)) throw Error("mesh fitting: smoothness must be >= 0, stiffness > 0");
  if (subdivisions < 0 || subdivisions > 3) throw Error("mesh fitting: subdivisions must be in 0..3");
  if (icp_iterations < 1 || attachment_rounds < 1) {
    throw Error("mesh fitting: icp_iterations and attachment_rounds must be >= 1");
  }
}

MeshFit FitMeshToBeads(const TriangleMesh& generic, const std::vector<Eigen::Vector3d>& beads,
                       const MeshFitOptions& options) {
  options.Check();
  generic.Check("generic mesh");
  std::vector<int> given;
  for (size_t b = 0; b < beads.size(); ++b) {
    if (beads[b].allFinite()) given.push_back(static_cast<int>(b));
  }
  if (given.size() < 4) throw Error(StrCat("mesh fitting: ", given.size(), " beads given; expected at least 4"));
  // 1. Similarity: bounding-box start, then closest-point iterations.
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(INFINITY), hi = -lo;
  for (int b : given) lo = lo.cwiseMin(beads[b]), hi = hi.cwiseMax(beads[b]);
  const Eigen::Vector3d mlo = generic.MinCorner(), mhi = generic.MaxCorner();
  const double s0 = (hi.x() - lo.x()) / (mhi.x() - mlo.x());
  struct Start {
    double log_scale;
    Eigen::Quaterniond q;
    Eigen::Vector3d t;
  };
  const auto median_distance = [&](const Start& s, std::vector<SurfacePoint>* closest) {
    const double scale = std::exp(s.log_scale);
    std::vector<double> d;
    closest->clear();
    for (int b : given) {
      const Eigen::Vector3d x = s.q.conjugate() * (beads[b] - s.t) / scale;
      closest->push_back(ClosestSurfacePoint(generic, x));
      d.push_back(std::abs(closest->back().distance * scale - options.bead_radius_m));
    }
    std::nth_element(d.begin(), d.begin() + d.size() / 2, d.end());
    return d[d.size() / 2];
  };
  Start best{0, Eigen::Quaterniond::Identity(), Eigen::Vector3d::Zero()};
  double best_cost = INFINITY;
  for (double ds : {0.85, 1.0, 1.15}) {
    for (double dy : {-0.2, 0.0, 0.2}) {
      const double s = s0 * ds;
      // x centres, the front-most points, and y tops shifted by a fraction of the height.
      Start start{std::log(s), Eigen::Quaterniond::Identity(),
                  Eigen::Vector3d(0.5 * (lo.x() + hi.x()) - s * 0.5 * (mlo.x() + mhi.x()),
                                  hi.y() - s * mhi.y() + dy * (hi.y() - lo.y()), hi.z() - s * mhi.z())};
      std::vector<SurfacePoint> closest;
      for (int it = 0; it < options.icp_iterations; ++it) {
        median_distance(start, &closest);
        ceres::Problem problem;
        for (size_t i = 0; i < given.size(); ++i) {
          const Eigen::Vector3d n = generic.TriangleNormal(closest[i].triangle);
          problem.AddResidualBlock(
              new ceres::AutoDiffCostFunction<SimilarityPointError, 3, 1, 4, 3>(
                  new SimilarityPointError(closest[i].point, n, options.bead_radius_m, beads[given[i]])),
              new ceres::HuberLoss(4 * options.huber_m), &start.log_scale, start.q.coeffs().data(), start.t.data());
        }
        problem.SetManifold(start.q.coeffs().data(), new ceres::EigenQuaternionManifold);
        SolveQuietly(ceres::DENSE_QR, &problem);
      }
      const double cost = median_distance(start, &closest);
      if (cost < best_cost) best_cost = cost, best = start;
    }
  }
  MeshFit fit;
  fit.scale = std::exp(best.log_scale);
  fit.rotation = best.q.normalized().toRotationMatrix();
  fit.translation = best.t;
  fit.mesh = generic;
  for (int i = 0; i < options.subdivisions; ++i) fit.mesh = SubdivideMidpoint(fit.mesh);
  for (Eigen::Vector3d& v : fit.mesh.vertices) v = fit.scale * fit.rotation * v + fit.translation;

  // 2. Attachments, and the similarity-only residuals (the baseline). A
  // bead whose nearest surface point is on the mesh's outer border lies
  // beyond it: attached there it would drag the border out into a fold.
  const OuterBorder border = FindOuterBorder(fit.mesh);
  const auto on_border = [&](const TriangleMesh& mesh, const SurfacePoint& p) {
    const auto& t = mesh.triangles[static_cast<size_t>(p.triangle)];
    for (int i = 0; i < 3; ++i) {
      if (p.barycentric[i] == 1.0) return border.vertices.count(t[i]) > 0;  // at a vertex
    }
    for (int i = 0; i < 3; ++i) {  // on the edge opposite a zero coordinate
      const int a = t[(i + 1) % 3], b = t[(i + 2) % 3];
      if (p.barycentric[i] == 0.0 && border.edges.count({std::min(a, b), std::max(a, b)})) return true;
    }
    return false;
  };
  const auto attach = [&](const TriangleMesh& mesh) {
    std::vector<BeadAttachment> out(beads.size());
    for (int b : given) {
      const SurfacePoint p = ClosestSurfacePoint(mesh, beads[b]);
      if (std::abs(p.distance - options.bead_radius_m) <= options.max_attachment_m && !on_border(mesh, p)) {
        out[static_cast<size_t>(b)] = {p.triangle, p.barycentric};
      }
    }
    return out;
  };
  fit.attachments = attach(fit.mesh);
  fit.similarity_residual_m.assign(beads.size(), kNaN);
  int attached = 0;
  for (size_t b = 0; b < beads.size(); ++b) {
    if (fit.attachments[b].triangle < 0) continue;
    ++attached;
    fit.similarity_residual_m[b] =
        (AttachedPoint(fit.mesh, fit.attachments[b], options.bead_radius_m) - beads[b]).norm();
  }
  if (attached < 4) {
    throw Error(StrCat("mesh fitting: ", attached, " beads within ", options.max_attachment_m * 1000,
                       " mm of the aligned mesh and inside its border; expected at least 4 (is the mesh in the "
                       "beads' axes: y up, z out?)"));
  }

  // 3. The regularised deformation, re-attaching between rounds.
  const std::vector<std::vector<int>> neighbours = Neighbours(fit.mesh);
  const TriangleMesh aligned = fit.mesh;
  std::vector<Eigen::Vector3d> offsets(aligned.vertices.size(), Eigen::Vector3d::Zero());
  for (int round = 0; round < options.attachment_rounds; ++round) {
    TriangleMesh current = aligned;
    for (size_t v = 0; v < offsets.size(); ++v) current.vertices[v] += offsets[v];
    if (round > 0) fit.attachments = attach(current);
    ceres::Problem problem;
    for (size_t b = 0; b < beads.size(); ++b) {
      const BeadAttachment& a = fit.attachments[b];
      if (a.triangle < 0) continue;
      const auto& tri = aligned.triangles[static_cast<size_t>(a.triangle)];
      const std::array<Eigen::Vector3d, 3> v = {aligned.vertices[static_cast<size_t>(tri[0])],
                                                aligned.vertices[static_cast<size_t>(tri[1])],
                                                aligned.vertices[static_cast<size_t>(tri[2])]};
      const Eigen::Vector3d normal_offset = options.bead_radius_m * current.TriangleNormal(a.triangle);
      problem.AddResidualBlock(new ceres::AutoDiffCostFunction<AttachedBeadError, 3, 3, 3, 3>(
                                   new AttachedBeadError(v, a.barycentric, normal_offset, beads[b])),
                               new ceres::HuberLoss(options.huber_m), offsets[static_cast<size_t>(tri[0])].data(),
                               offsets[static_cast<size_t>(tri[1])].data(), offsets[static_cast<size_t>(tri[2])].data());
    }
    const Eigen::Matrix3d stiff = std::sqrt(options.stiffness) * Eigen::Matrix3d::Identity();
    for (size_t v = 0; v < offsets.size(); ++v) {
      problem.AddResidualBlock(new ceres::NormalPrior(stiff, Eigen::Vector3d::Zero()), nullptr, offsets[v].data());
      if (neighbours[v].empty() || options.smoothness == 0) continue;
      std::vector<double*> blocks = {offsets[v].data()};
      for (int u : neighbours[v]) blocks.push_back(offsets[static_cast<size_t>(u)].data());
      problem.AddResidualBlock(new OffsetLaplacian(static_cast<int>(neighbours[v].size()), options.smoothness),
                               nullptr, blocks);
    }
    SolveQuietly(ceres::SPARSE_NORMAL_CHOLESKY, &problem);
  }
  for (size_t v = 0; v < offsets.size(); ++v) fit.mesh.vertices[v] = aligned.vertices[v] + offsets[v];
  fit.residual_m.assign(beads.size(), kNaN);
  for (size_t b = 0; b < beads.size(); ++b) {
    if (fit.attachments[b].triangle < 0) continue;
    fit.residual_m[b] = (AttachedPoint(fit.mesh, fit.attachments[b], options.bead_radius_m) - beads[b]).norm();
  }
  for (size_t v = 0; v < offsets.size(); ++v) {
    fit.max_offset_m = std::max(fit.max_offset_m, offsets[v].norm());
    if (neighbours[v].empty()) continue;
    Eigen::Vector3d mean = Eigen::Vector3d::Zero();
    for (int u : neighbours[v]) mean += offsets[static_cast<size_t>(u)];
    fit.max_laplacian_m =
        std::max(fit.max_laplacian_m, (offsets[v] - mean / static_cast<double>(neighbours[v].size())).norm());
  }
  return fit;
}

struct MeshDeformer::Impl {
  TriangleMesh mesh;
  double radius = 0.0;
  Eigen::SparseMatrix<double> bead_rows;  // attached beads x V (barycentric weights)
  std::vector<int> bead_of_row;
  Eigen::SparseMatrix<double> regulariser;  // smoothness L^T L + stiffness I
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver;
  std::vector<BeadAttachment> attachments;
};

MeshDeformer::MeshDeformer(const MeshFit& fit, const MeshFitOptions& options) {
  options.Check();
  auto impl = std::make_shared<Impl>();
  impl->mesh = fit.mesh;
  impl->radius = options.bead_radius_m;
  impl->attachments = fit.attachments;
  const int nv = fit.mesh.num_vertices();
  std::vector<Eigen::Triplet<double>> rows;
  for (size_t b = 0; b < fit.attachments.size(); ++b) {
    const BeadAttachment& a = fit.attachments[b];
    if (a.triangle < 0) continue;
    const int r = static_cast<int>(impl->bead_of_row.size());
    impl->bead_of_row.push_back(static_cast<int>(b));
    for (int i = 0; i < 3; ++i) rows.emplace_back(r, fit.mesh.triangles[static_cast<size_t>(a.triangle)][i], a.barycentric[i]);
  }
  impl->bead_rows.resize(static_cast<int>(impl->bead_of_row.size()), nv);
  impl->bead_rows.setFromTriplets(rows.begin(), rows.end());
  // The same objective as FitMeshToBeads's deformation, per axis (it is
  // isotropic): N = B^T B + smoothness L^T L + stiffness I.
  const std::vector<std::vector<int>> neighbours = Neighbours(fit.mesh);
  std::vector<Eigen::Triplet<double>> lap;
  for (int v = 0; v < nv; ++v) {
    if (neighbours[static_cast<size_t>(v)].empty()) continue;
    lap.emplace_back(v, v, 1.0);
    for (int u : neighbours[static_cast<size_t>(v)]) {
      lap.emplace_back(v, u, -1.0 / static_cast<double>(neighbours[static_cast<size_t>(v)].size()));
    }
  }
  Eigen::SparseMatrix<double> l(nv, nv), identity(nv, nv);
  l.setFromTriplets(lap.begin(), lap.end());
  identity.setIdentity();
  impl->regulariser = options.smoothness * Eigen::SparseMatrix<double>(l.transpose() * l) + options.stiffness * identity;
  impl->solver.compute(Eigen::SparseMatrix<double>(impl->bead_rows.transpose() * impl->bead_rows) + impl->regulariser);
  if (impl->solver.info() != Eigen::Success) throw InternalError("mesh deformer: the normal equations are singular");
  impl_ = impl;
}

Eigen::MatrixXd MeshDeformer::Offsets(const std::vector<Eigen::Vector3d>& displacement) const {
  FACEWORK_CHECK_EQ(displacement.size(), impl_->attachments.size());
  const Eigen::Index rows = static_cast<Eigen::Index>(impl_->bead_of_row.size());
  Eigen::MatrixXd rhs = Eigen::MatrixXd::Zero(rows, 3);
  std::vector<Eigen::Triplet<double>> keep;
  bool all = true;
  for (Eigen::Index r = 0; r < rows; ++r) {
    const Eigen::Vector3d& d = displacement[static_cast<size_t>(impl_->bead_of_row[static_cast<size_t>(r)])];
    if (d.allFinite()) {
      rhs.row(r) = d.transpose();
      keep.emplace_back(r, r, 1.0);
    } else {
      all = false;
    }
  }
  if (all) return impl_->solver.solve(Eigen::MatrixXd(impl_->bead_rows.transpose() * rhs));
  // Beads not seen drop out of the normal equations: a factorisation of its own.
  Eigen::SparseMatrix<double> mask(rows, rows);
  mask.setFromTriplets(keep.begin(), keep.end());
  const Eigen::SparseMatrix<double> b = mask * impl_->bead_rows;
  Eigen::SimplicialLDLT<Eigen::SparseMatrix<double>> solver(
      Eigen::SparseMatrix<double>(b.transpose() * b) + impl_->regulariser);
  if (solver.info() != Eigen::Success) throw InternalError("mesh deformer: the normal equations are singular");
  return solver.solve(Eigen::MatrixXd(b.transpose() * rhs));
}

std::vector<double> MeshDeformer::Residuals(const Eigen::MatrixXd& offsets,
                                            const std::vector<Eigen::Vector3d>& target) const {
  TriangleMesh m = impl_->mesh;
  for (size_t v = 0; v < m.vertices.size(); ++v) m.vertices[v] += offsets.row(static_cast<Eigen::Index>(v)).transpose();
  std::vector<double> out(target.size(), kNaN);
  for (size_t b = 0; b < target.size() && b < impl_->attachments.size(); ++b) {
    if (impl_->attachments[b].triangle < 0 || !target[b].allFinite()) continue;
    out[b] = (AttachedPoint(m, impl_->attachments[b], impl_->radius) - target[b]).norm();
  }
  return out;
}

std::optional<Rigid3d> ChartFromBeads(const std::vector<Eigen::Vector3d>& beads,
                                      const std::vector<std::optional<std::array<double, 3>>>& nominal_m) {
  FACEWORK_CHECK_EQ(beads.size(), nominal_m.size());
  std::vector<Eigen::Vector3d> src, dst;
  for (size_t b = 0; b < beads.size(); ++b) {
    if (!beads[b].allFinite() || !nominal_m[b]) continue;
    src.push_back(beads[b]);
    dst.emplace_back((*nominal_m[b])[0], (*nominal_m[b])[1], (*nominal_m[b])[2]);
  }
  if (src.size() < 3) return std::nullopt;
  double s = 1.0;
  Eigen::Matrix3d r;
  Eigen::Vector3d t;
  FitSimilarity(src, dst, &s, &r, &t, true);
  // Keep the beads' size: rotate about their centroid onto the chart's centroid.
  Eigen::Vector3d cs = Eigen::Vector3d::Zero(), cd = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < src.size(); ++i) cs += src[i], cd += dst[i];
  cs /= static_cast<double>(src.size()), cd /= static_cast<double>(src.size());
  return Rigid3d(Eigen::Quaterniond(r), cd - r * cs);
}

MeshFit TransformMeshFit(const MeshFit& fit, const Rigid3d& to_from_fit) {
  MeshFit out = fit;
  const Eigen::Matrix3d r = to_from_fit.rotation.toRotationMatrix();
  for (Eigen::Vector3d& v : out.mesh.vertices) v = to_from_fit * v;
  out.rotation = r * fit.rotation;
  out.translation = r * fit.translation + to_from_fit.translation;
  return out;
}

void WriteMeshFit(const MeshFit& fit, const std::vector<std::string>& bead_ids, const std::filesystem::path& path) {
  FACEWORK_CHECK_EQ(bead_ids.size(), fit.attachments.size());
  nlohmann::json j = {{"format", "facework-mesh-fit"}, {"format_version", 1}, {"scale", fit.scale}};
  j["rotation"] = nlohmann::json::array();
  for (int i = 0; i < 9; ++i) j["rotation"].push_back(fit.rotation(i / 3, i % 3));
  j["translation"] = {fit.translation.x(), fit.translation.y(), fit.translation.z()};
  j["vertices"] = nlohmann::json::array();
  for (const Eigen::Vector3d& v : fit.mesh.vertices) {
    for (int i = 0; i < 3; ++i) j["vertices"].push_back(v[i]);
  }
  j["triangles"] = nlohmann::json::array();
  for (const auto& t : fit.mesh.triangles) j["triangles"].push_back({t[0], t[1], t[2]});
  j["beads"] = nlohmann::json::array();
  const auto mm = [](double m) { return std::isfinite(m) ? nlohmann::json(1000 * m) : nlohmann::json(nullptr); };
  for (size_t b = 0; b < bead_ids.size(); ++b) {
    const BeadAttachment& a = fit.attachments[b];
    j["beads"].push_back({{"id", bead_ids[b]},
                          {"triangle", a.triangle},
                          {"barycentric", {a.barycentric[0], a.barycentric[1], a.barycentric[2]}},
                          {"residual_mm", mm(fit.residual_m[b])},
                          {"similarity_residual_mm", mm(fit.similarity_residual_m[b])}});
  }
  j["max_laplacian_mm"] = 1000 * fit.max_laplacian_m;
  j["max_offset_mm"] = 1000 * fit.max_offset_m;
  WriteFileAtomically(path, j.dump(1) + "\n");
}

MeshFit ReadMeshFit(const std::filesystem::path& path, std::vector<std::string>* bead_ids) {
  const nlohmann::json doc = JsonValue::ParseFile(path);
  const JsonValue root(doc, path.string(), "");
  root.ExpectOnlyKeys({"format", "format_version", "scale", "rotation", "translation", "vertices", "triangles",
                       "beads", "max_laplacian_mm", "max_offset_mm"});
  if (root.Member("format").String() != "facework-mesh-fit") {
    root.Member("format").Fail("expected \"facework-mesh-fit\", got " + root.Member("format").Got());
  }
  root.Member("format_version").IntegerInRange(1, 1);
  MeshFit fit;
  fit.scale = root.Member("scale").PositiveNumber();
  const JsonValue r = root.Member("rotation"), t = root.Member("translation"), v = root.Member("vertices");
  if (r.ArraySize() != 9) r.Fail("expected 9 numbers");
  if (t.ArraySize() != 3) t.Fail("expected 3 numbers");
  for (int i = 0; i < 9; ++i) fit.rotation(i / 3, i % 3) = r.Element(static_cast<size_t>(i)).Number();
  for (int i = 0; i < 3; ++i) fit.translation[i] = t.Element(static_cast<size_t>(i)).Number();
  if (v.ArraySize() % 3 != 0 || v.ArraySize() == 0) v.Fail("expected 3 numbers per vertex");
  for (size_t i = 0; i < v.ArraySize(); i += 3) {
    fit.mesh.vertices.emplace_back(v.Element(i).Number(), v.Element(i + 1).Number(), v.Element(i + 2).Number());
  }
  const int64_t nv = static_cast<int64_t>(fit.mesh.vertices.size());
  const JsonValue tris = root.Member("triangles");
  for (size_t i = 0; i < tris.ArraySize(); ++i) {
    const JsonValue tri = tris.Element(i);
    if (tri.ArraySize() != 3) tri.Fail("expected 3 vertex indices");
    fit.mesh.triangles.push_back({static_cast<int>(tri.Element(0).IntegerInRange(0, nv - 1)),
                                  static_cast<int>(tri.Element(1).IntegerInRange(0, nv - 1)),
                                  static_cast<int>(tri.Element(2).IntegerInRange(0, nv - 1))});
  }
  const JsonValue beads = root.Member("beads");
  bead_ids->clear();
  for (size_t i = 0; i < beads.ArraySize(); ++i) {
    const JsonValue b = beads.Element(i);
    b.ExpectOnlyKeys({"id", "triangle", "barycentric", "residual_mm", "similarity_residual_mm"});
    bead_ids->push_back(b.Member("id").Identifier());
    BeadAttachment a;
    a.triangle = static_cast<int>(b.Member("triangle").IntegerInRange(-1, fit.mesh.num_triangles() - 1));
    const JsonValue bary = b.Member("barycentric");
    if (bary.ArraySize() != 3) bary.Fail("expected 3 numbers");
    for (int k = 0; k < 3; ++k) a.barycentric[k] = bary.Element(static_cast<size_t>(k)).Number();
    fit.attachments.push_back(a);
    const auto metres = [](const JsonValue& x) { return x.raw().is_null() ? kNaN : 1e-3 * x.Number(); };
    fit.residual_m.push_back(metres(b.Member("residual_mm")));
    fit.similarity_residual_m.push_back(metres(b.Member("similarity_residual_mm")));
  }
  fit.max_laplacian_m = 1e-3 * root.Member("max_laplacian_mm").Number();
  fit.max_offset_m = 1e-3 * root.Member("max_offset_mm").Number();
  fit.mesh.Check(path.string());
  return fit;
}

MeshModel MakeMeshModel(const MeshFit& fit, const MeshFitOptions& options, const ArticulatoryModel& model) {
  FACEWORK_CHECK_EQ(static_cast<int>(fit.attachments.size()), model.num_beads());
  const MeshDeformer deformer(fit, options);
  std::vector<Eigen::Vector3d> to_mean(fit.attachments.size(), Eigen::Vector3d::Zero());
  for (int b = 0; b < model.num_beads(); ++b) {
    if (fit.attachments[static_cast<size_t>(b)].triangle < 0) continue;
    to_mean[static_cast<size_t>(b)] = model.pca.mean.segment<3>(3 * b) -
                                      AttachedPoint(fit.mesh, fit.attachments[static_cast<size_t>(b)], options.bead_radius_m);
  }
  MeshModel out;
  out.triangles = fit.mesh.triangles;
  const Eigen::MatrixXd mean_offsets = deformer.Offsets(to_mean);
  out.mean.resize(fit.mesh.num_vertices(), 3);
  for (int v = 0; v < fit.mesh.num_vertices(); ++v) {
    out.mean.row(v) = fit.mesh.vertices[static_cast<size_t>(v)].transpose() + mean_offsets.row(v);
  }
  for (int k = 0; k < model.num_parameters(); ++k) {
    std::vector<Eigen::Vector3d> loading(fit.attachments.size());
    for (int b = 0; b < model.num_beads(); ++b) {
      loading[static_cast<size_t>(b)] = model.pca.loadings.block<1, 3>(k, 3 * b).transpose();
    }
    out.loadings.push_back(deformer.Offsets(loading));
  }
  return out;
}

}  // namespace facework
