#include "samples/virtual_face.h"

#include <algorithm>
#include <cmath>

#include <Eigen/Geometry>

#include "core/error.h"
#include "samples/embedded_data.h"

namespace facework {
namespace {

constexpr double kHeadWidth_m = 0.14;
// The condyle axis: x axis through (y, z) = (0, -5 cm).
const Eigen::Vector3d kCondyle(0.0, 0.0, -0.0497);
constexpr double kJawRadPerUnit = 5.0 * M_PI / 180.0;
// The neck: an elliptic cylinder behind the chin, and the heights of the
// neck rows as fractions of the way from the jaw outline down to the collar.
constexpr double kNeckCentreZ = -0.086;
constexpr double kNeckRadiusX = 0.054;
constexpr double kNeckRadiusZ = 0.055;
constexpr double kCollarTopY = -0.155;
constexpr double kCollarBottomY = -0.172;

double SmoothStep(double edge0, double edge1, double x) {
  const double t = std::clamp((x - edge0) / (edge1 - edge0), 0.0, 1.0);
  return t * t * (3.0 - 2.0 * t);
}

double Gauss2(double dx, double sx, double dy, double sy) {
  return std::exp(-(dx * dx / (sx * sx) + dy * dy / (sy * sy)));
}

bool IsUpper(const Eigen::Vector3d& p) { return p.y() > VirtualFace::MouthLineY(p.x()); }

}  // namespace

double VirtualFace::MouthLineY(double x) {
  const double ax = std::abs(x);
  if (ax <= kMouthHalfWidth) {
    const double u = ax / kMouthHalfWidth;
    return kMouthCentreY - 0.0014 * u * u;
  }
  return kMouthCentreY - 0.0014 - 0.3 * (ax - kMouthHalfWidth);
}

double VirtualFace::LipHeightAt(double x, double midline_height) {
  const double u = x / (kMouthHalfWidth + 0.0015);
  return midline_height * std::sqrt(std::max(0.0, 1.0 - u * u));
}

VirtualFace VirtualFace::Create() {
  return FromObj(EmbeddedFile("canonical_face_model.obj"), "canonical_face_model.obj");
}

VirtualFace VirtualFace::FromObj(std::string_view obj_text, const std::string& name) {
  VirtualFace face;
  face.mesh_ = ParseObj(obj_text, name);
  face.mesh_.Check(name);
  if (face.mesh_.num_vertices() < 100) {
    throw Error(StrCat(name, ": expected a face mesh like MediaPipe's (468 vertices), got ",
                       face.mesh_.num_vertices(), " vertices"));
  }
  const Eigen::Vector3d lo = face.mesh_.MinCorner();
  const Eigen::Vector3d hi = face.mesh_.MaxCorner();
  const double scale = kHeadWidth_m / (hi.x() - lo.x());
  const double x0 = 0.5 * (lo.x() + hi.x());
  for (Eigen::Vector3d& v : face.mesh_.vertices) {
    v = Eigen::Vector3d((v.x() - x0) * scale, v.y() * scale, v.z() * scale);
  }
  face.num_face_vertices_ = face.mesh_.num_vertices();
  for (const Eigen::Vector3d& v : face.mesh_.vertices) {
    face.weights_.push_back(face.ComputeWeights(v, false, 0.0));
  }
  face.materials_.assign(face.mesh_.triangles.size(), SurfaceMaterial::kSkin);
  face.ClassifyTriangles();
  face.AddNeck();
  // Lip vermilion: a lens around the mouth line, fuller in the middle.
  for (const Eigen::Vector3d& v : face.mesh_.vertices) {
    const double d = v.y() - MouthLineY(v.x());
    const double half_height = LipHeightAt(v.x(), d > 0 ? kUpperLipHeight : kLowerLipHeight);
    const double front = SmoothStep(0.0, 0.012, v.z());
    face.lip_redness_.push_back(front * SmoothStep(half_height + 0.0012, half_height - 0.0012,
                                                   std::abs(d)));
  }
  return face;
}

SkinWeights VirtualFace::ComputeWeights(const Eigen::Vector3d& p, bool neck,
                                        double neck_depth) const {
  SkinWeights w;
  const double x = p.x(), y = p.y(), z = p.z();
  // Jaw: sharp across the lips, blending over a band that widens laterally.
  const double lateral = std::max(0.0, std::abs(x) - kMouthHalfWidth);
  const double band = 0.0006 + 0.8 * lateral;
  w.jaw = SmoothStep(-band, band, MouthLineY(x) - y);
  if (neck) w.jaw *= (1.0 - neck_depth) * (1.0 - neck_depth);
  const bool upper = IsUpper(p);
  const double front = SmoothStep(-0.015, 0.015, z);
  w.rounding = Gauss2(x, 0.026, y - kMouthCentreY, 0.015) * front;
  w.upper_lip = upper ? Gauss2(x, 0.020, y + 0.034, 0.008) * front : 0.0;
  w.lower_lip = upper ? 0.0 : Gauss2(x, 0.020, y + 0.044, 0.008) * front;
  w.smile = Gauss2(std::abs(x) - 0.027, 0.014, y + 0.036, 0.020) * SmoothStep(-0.03, 0.0, z);
  // Throat: the larynx and hyoid lie under the front of the neck.
  const double submental = SmoothStep(-0.075, -0.095, y);
  w.throat = Gauss2(x, 0.030, y + 0.115, 0.022) * (neck ? 1.0 : submental);
  if (neck) {
    w.rounding = w.upper_lip = w.lower_lip = w.smile = 0.0;
  }
  return w;
}

Eigen::Vector3d VirtualFace::DeformVertex(int v, const FaceParams& p) const {
  const Eigen::Vector3d& r = mesh_.vertices[v];
  const SkinWeights& w = weights_[v];
  Eigen::Vector3d q = r;
  // Soft tissue at rest.
  q += p[kLipRounding] * w.rounding *
       Eigen::Vector3d(-0.45 * r.x(), 0.10 * (r.y() - MouthLineY(r.x())), 0.005);
  q += p[kUpperLip] * w.upper_lip * Eigen::Vector3d(0.0, 0.003, 0.0008);
  q += p[kLowerLip] * w.lower_lip * Eigen::Vector3d(0.0, 0.004, -0.0012);
  q += p[kThroat] * w.throat * Eigen::Vector3d(0.0, 0.007, 0.001);
  const double side = r.x() >= 0 ? 1.0 : -1.0;
  q += p[kSmile] * w.smile * Eigen::Vector3d(0.004 * side, 0.003, -0.0015);
  // Then the jaw carries what it holds.
  if (w.jaw > 0.0) {
    q.z() += p[kJawAdvance] * w.jaw * 0.002;
    const double angle = p[kJawOpen] * w.jaw * kJawRadPerUnit;
    q = kCondyle + Eigen::AngleAxisd(angle, Eigen::Vector3d::UnitX()) * (q - kCondyle);
  }
  return q;
}

void VirtualFace::DeformVertices(const FaceParams& p, std::vector<Eigen::Vector3d>* out) const {
  out->resize(mesh_.vertices.size());
  for (int v = 0; v < mesh_.num_vertices(); ++v) (*out)[v] = DeformVertex(v, p);
}

void VirtualFace::ClassifyTriangles() {
  for (int t = 0; t < mesh_.num_triangles(); ++t) {
    const auto& tri = mesh_.triangles[t];
    int upper = 0;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (const int v : tri) {
      upper += IsUpper(mesh_.vertices[v]);
      centroid += mesh_.vertices[v] / 3.0;
    }
    const bool bridges = upper > 0 && upper < 3;
    if (bridges && std::abs(centroid.x()) < kMouthHalfWidth + 0.002 &&
        std::abs(centroid.y() - MouthLineY(centroid.x())) < 0.006) {
      materials_[t] = SurfaceMaterial::kMouth;
    }
  }
}

void VirtualFace::AddNeck() {
  // The part of the boundary below the jaw line, in boundary order.
  const std::vector<std::vector<int>> loops = mesh_.BoundaryLoops();
  FACEWORK_CHECK(!loops.empty());
  const std::vector<int>& loop =
      *std::max_element(loops.begin(), loops.end(),
                        [](const auto& a, const auto& b) { return a.size() < b.size(); });
  constexpr double kCutY = -0.03;
  size_t start = 0;
  while (start < loop.size() && mesh_.vertices[loop[start]].y() < kCutY) ++start;
  std::vector<int> outline;
  for (size_t k = 0; k < loop.size(); ++k) {
    const int v = loop[(start + k) % loop.size()];
    if (mesh_.vertices[v].y() < kCutY) {
      outline.push_back(v);
    } else if (!outline.empty()) {
      break;
    }
  }
  if (outline.size() < 4) throw Error("face mesh: no jaw outline found below the mouth to hang a neck on");
  const double fractions[] = {0.15, 0.4, 0.7, 1.0};
  const double blends[] = {0.5, 1.0, 1.0, 1.0};
  std::vector<std::vector<int>> rows = {outline};
  const int num_rows = 5;
  for (int k = 0; k < num_rows; ++k) {
    std::vector<int> row;
    for (const int b : outline) {
      const Eigen::Vector3d& pb = mesh_.vertices[b];
      const double phi = std::atan2(pb.z() - kNeckCentreZ, pb.x());
      const double y = k < 4 ? pb.y() + fractions[k] * (kCollarTopY - pb.y()) : kCollarBottomY;
      const double blend = k < 4 ? blends[k] : 1.0;
      // The collar stands slightly off the skin.
      const double grow = k == 4 ? 1.08 : 1.0;
      const Eigen::Vector3d on_neck(grow * kNeckRadiusX * std::cos(phi), y,
                                    kNeckCentreZ + grow * kNeckRadiusZ * std::sin(phi));
      const Eigen::Vector3d p = (1.0 - blend) * Eigen::Vector3d(pb.x(), y, pb.z()) + blend * on_neck;
      row.push_back(mesh_.num_vertices());
      mesh_.vertices.push_back(p);
      if (!mesh_.uvs.empty()) {
        mesh_.uvs.push_back(mesh_.uvs[b] + Eigen::Vector2d(0.0, 0.04 * (k + 1)));
      }
      weights_.push_back(ComputeWeights(p, true, std::min(1.0, (k + 1) / 3.0)));
      weights_.back().jaw = weights_[b].jaw * std::pow(std::max(0.0, 1.0 - (k + 1) / 3.0), 2.0);
    }
    rows.push_back(row);
  }
  // Quads between rows, oriented away from the neck axis.
  for (int k = 0; k < num_rows; ++k) {
    const SurfaceMaterial material = k == num_rows - 1 ? SurfaceMaterial::kCollar : SurfaceMaterial::kSkin;
    for (size_t i = 0; i + 1 < outline.size(); ++i) {
      const int a = rows[k][i], b = rows[k][i + 1], c = rows[k + 1][i + 1], d = rows[k + 1][i];
      std::array<int, 3> t1 = {a, d, c};
      std::array<int, 3> t2 = {a, c, b};
      const Eigen::Vector3d n = (mesh_.vertices[d] - mesh_.vertices[a]).cross(mesh_.vertices[c] - mesh_.vertices[a]);
      const Eigen::Vector3d centre = (mesh_.vertices[a] + mesh_.vertices[c]) / 2.0;
      const Eigen::Vector3d outward(centre.x(), 0.0, centre.z() - kNeckCentreZ);
      if (n.dot(outward) < 0) {
        std::swap(t1[1], t1[2]);
        std::swap(t2[1], t2[2]);
      }
      mesh_.triangles.push_back(t1);
      mesh_.triangles.push_back(t2);
      materials_.push_back(material);
      materials_.push_back(material);
    }
  }
}

std::optional<VirtualFace::RayHit> VirtualFace::CastRay(const Eigen::Vector3d& origin,
                                                       const Eigen::Vector3d& direction) const {
  // Moller & Trumbore (1997) ray-triangle intersection, nearest hit.
  std::optional<RayHit> best;
  for (int t = 0; t < mesh_.num_triangles(); ++t) {
    if (materials_[t] != SurfaceMaterial::kSkin) continue;
    const auto& tri = mesh_.triangles[t];
    const Eigen::Vector3d& v0 = mesh_.vertices[tri[0]];
    const Eigen::Vector3d e1 = mesh_.vertices[tri[1]] - v0;
    const Eigen::Vector3d e2 = mesh_.vertices[tri[2]] - v0;
    const Eigen::Vector3d p = direction.cross(e2);
    const double det = e1.dot(p);
    if (std::abs(det) < 1e-15) continue;
    const Eigen::Vector3d s = origin - v0;
    const double u = s.dot(p) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d q = s.cross(e1);
    const double v = direction.dot(q) / det;
    if (v < 0 || u + v > 1) continue;
    const double dist = e2.dot(q) / det;
    if (dist <= 0 || (best && dist >= best->distance)) continue;
    RayHit hit;
    hit.triangle = t;
    hit.barycentric = Eigen::Vector3d(1 - u - v, u, v);
    hit.point = origin + dist * direction;
    hit.distance = dist;
    best = hit;
  }
  return best;
}

}  // namespace facework
