#include "samples/bead_layout.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <limits>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

// A line of beads: `count` points at parameters u in [0, 1] mapped to the
// frontal (x, y) plane of the head frame [m], each cast along -z.
struct BeadLine {
  const char* name;
  int count;
  std::function<Eigen::Vector2d(double u)> at;
  // Region of a point: a fixed one, or upper/lower lip by side of the mouth.
  std::function<std::string(const Eigen::Vector2d&)> region;
};

double LipHalfHeight(double x, double full) { return VirtualFace::LipHeightAt(x, full); }

std::string BySide(const Eigen::Vector2d& p) {
  if (std::abs(p.x()) > 0.032) return "cheek";
  return p.y() > VirtualFace::MouthLineY(p.x()) ? "upper_lip" : "lower_lip";
}

std::function<std::string(const Eigen::Vector2d&)> Fixed(const char* region) {
  return [region](const Eigen::Vector2d&) { return std::string(region); };
}

double Lerp(double a, double b, double u) { return a + (b - a) * u; }

// Points evenly spaced over [0, 1], or the middle for one point.
double Spread(int i, int n) { return n == 1 ? 0.5 : static_cast<double>(i) / (n - 1); }

std::vector<BeadLine> DefaultLines() {
  using V = Eigen::Vector2d;
  const double yc = VirtualFace::kMouthCentreY;
  std::vector<BeadLine> lines;
  lines.push_back({"upper_lip_outer", 7, [](double u) {
    const double x = Lerp(-0.017, 0.017, u);
    return V(x, VirtualFace::MouthLineY(x) + LipHalfHeight(x, VirtualFace::kUpperLipHeight) - 0.0012);
  }, Fixed("upper_lip")});
  lines.push_back({"lower_lip_outer", 7, [](double u) {
    const double x = Lerp(-0.017, 0.017, u);
    return V(x, VirtualFace::MouthLineY(x) - LipHalfHeight(x, VirtualFace::kLowerLipHeight) + 0.0012);
  }, Fixed("lower_lip")});
  lines.push_back({"lip_corner", 2, [](double u) {
    const double x = u < 0.5 ? -0.0212 : 0.0212;
    return V(x, VirtualFace::MouthLineY(x));
  }, Fixed("lip_corner")});
  lines.push_back({"upper_lip_inner", 5, [](double u) {
    const double x = Lerp(-0.012, 0.012, u);
    return V(x, VirtualFace::MouthLineY(x) + LipHalfHeight(x, 0.0027));
  }, Fixed("inner_lip")});
  lines.push_back({"lower_lip_inner", 5, [](double u) {
    const double x = Lerp(-0.012, 0.012, u);
    return V(x, VirtualFace::MouthLineY(x) - LipHalfHeight(x, 0.0030));
  }, Fixed("inner_lip")});
  // Perioral rings: ellipses around the mouth, Langer's lines there run
  // parallel to the lips.
  const auto ring = [yc](double a, double up, double down) {
    return [=](double u) {
      const double angle = 2.0 * M_PI * u;
      const double s = std::sin(angle);
      return V(a * std::cos(angle), yc + (s > 0 ? up : down) * s);
    };
  };
  lines.push_back({"perioral_inner", 14, [ring](double u) { return ring(0.030, 0.0125, 0.0135)(u * 13.0 / 14.0); }, BySide});
  lines.push_back({"perioral_outer", 16, [ring](double u) { return ring(0.040, 0.0165, 0.0220)(u * 15.0 / 16.0 + 1.0 / 32.0); }, BySide});
  // Cheeks: oblique lines from the nasolabial region down and out.
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? -1.0 : 1.0;
    for (int j = 0; j < 3; ++j) {
      static const char* names[2][3] = {{"cheek_r1", "cheek_r2", "cheek_r3"},
                                        {"cheek_l1", "cheek_l2", "cheek_l3"}};
      lines.push_back({names[side][j], 5, [s, j](double u) {
        return V(s * Lerp(0.046 + 0.007 * j, 0.050 + 0.004 * j, u),
                 Lerp(-0.008 - 0.003 * j, -0.044 + 0.007 * j, u));
      }, Fixed("cheek")});
    }
  }
  lines.push_back({"chin_upper", 5, [](double u) {
    const double x = Lerp(-0.022, 0.022, u);
    return V(x, -0.068 + 6.0 * x * x);
  }, Fixed("chin")});
  lines.push_back({"chin_lower", 5, [](double u) {
    const double x = Lerp(-0.018, 0.018, u);
    return V(x, -0.078 + 6.0 * x * x);
  }, Fixed("chin")});
  for (int side = 0; side < 2; ++side) {
    const double s = side == 0 ? -1.0 : 1.0;
    lines.push_back({side == 0 ? "jaw_r" : "jaw_l", 7, [s](double u) {
      return V(s * Lerp(0.027, 0.058, u), Lerp(-0.080, -0.050, u * u));
    }, Fixed("jaw")});
  }
  for (int row = 0; row < 3; ++row) {
    static const char* names[3] = {"throat_1", "throat_2", "throat_3"};
    lines.push_back({names[row], 5, [row](double u) {
      return V(Lerp(-0.024, 0.024, u), -0.100 - 0.015 * row);
    }, Fixed("throat")});
  }
  return lines;
}

// Rigid bead candidates: (name, region, ray origin, ray direction).
struct RigidSpot {
  const char* name;
  const char* region;
  Eigen::Vector3d origin;
  Eigen::Vector3d direction;
};

std::vector<RigidSpot> RigidSpots() {
  const Eigen::Vector3d back(0, 0, -1);
  return {
      {"forehead_centre", "forehead", {0.0, 0.062, 0.2}, back},
      {"forehead_right", "forehead", {-0.03, 0.058, 0.2}, back},
      {"forehead_left", "forehead", {0.03, 0.058, 0.2}, back},
      {"nose_bridge", "nose", {0.0, 0.022, 0.2}, back},
      {"temple_right", "temple", {-0.2, 0.035, 0.07}, Eigen::Vector3d(1, 0, -0.35).normalized()},
      {"temple_left", "temple", {0.2, 0.035, 0.07}, Eigen::Vector3d(-1, 0, -0.35).normalized()},
      {"forehead_low", "forehead", {0.0, 0.042, 0.2}, back},
      {"forehead_far_right", "forehead", {-0.05, 0.045, 0.2}, back},
      {"forehead_far_left", "forehead", {0.05, 0.045, 0.2}, back},
      {"nose_right", "nose", {-0.010, 0.008, 0.2}, back},
      {"nose_left", "nose", {0.010, 0.008, 0.2}, back},
      {"brow_right", "forehead", {-0.022, 0.035, 0.2}, back},
  };
}

// Nearest skin-triangle corner to a frontal point, as an attachment fallback.
VirtualFace::RayHit NearestSkinVertex(const VirtualFace& face, const Eigen::Vector2d& xy) {
  const TriangleMesh& mesh = face.rest_mesh();
  VirtualFace::RayHit best;
  double best_d = std::numeric_limits<double>::infinity();
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    if (face.triangle_materials()[t] != SurfaceMaterial::kSkin) continue;
    for (int k = 0; k < 3; ++k) {
      const Eigen::Vector3d& v = mesh.vertices[mesh.triangles[t][k]];
      const double d = (v.head<2>() - xy).squaredNorm() - 1e-6 * v.z();
      if (d < best_d) {
        best_d = d;
        best.triangle = t;
        best.barycentric = Eigen::Vector3d::Zero();
        best.barycentric[k] = 1.0;
        best.point = v;
      }
    }
  }
  return best;
}

VirtualBead Attach(const VirtualFace& face, const VirtualFace::RayHit& hit,
                   const std::vector<Eigen::Vector3d>& normals, double radius) {
  const TriangleMesh& mesh = face.rest_mesh();
  VirtualBead bead;
  bead.triangle = hit.triangle;
  bead.barycentric = hit.barycentric;
  const auto& tri = mesh.triangles[hit.triangle];
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) n += hit.barycentric[k] * normals[tri[k]];
  bead.rest_normal = n.normalized();
  bead.rest_centre = mesh.PointAt(hit.triangle, hit.barycentric) + radius * bead.rest_normal;
  return bead;
}

// Shares `total` among lines in proportion to their default counts (largest
// remainder), at least one each when total allows.
std::vector<int> ShareCounts(const std::vector<BeadLine>& lines, int total) {
  int default_total = 0;
  for (const BeadLine& l : lines) default_total += l.count;
  std::vector<int> counts(lines.size());
  std::vector<std::pair<double, size_t>> remainders;
  int assigned = 0;
  for (size_t i = 0; i < lines.size(); ++i) {
    const double exact = static_cast<double>(total) * lines[i].count / default_total;
    counts[i] = static_cast<int>(std::floor(exact));
    assigned += counts[i];
    remainders.emplace_back(-(exact - counts[i]), i);
  }
  std::sort(remainders.begin(), remainders.end());
  for (int k = 0; assigned < total; ++k, ++assigned) counts[remainders[k % remainders.size()].second]++;
  return counts;
}

}  // namespace

void BeadLayoutOptions::Check() const {
  if (num_beads < 10 || num_beads > 400) {
    throw Error(StrCat("bead layout: --beads must be in [10, 400], got ", num_beads));
  }
  if (num_rigid < 3 || num_rigid > 12) {
    throw Error(StrCat("bead layout: --rigid-beads must be in [3, 12], got ", num_rigid));
  }
  if (!(radius_m >= 0.0005 && radius_m <= 0.005)) {
    throw Error(StrCat("bead layout: bead radius must be in [0.5, 5] mm, got ", radius_m * 1000, " mm"));
  }
  if (!palette.empty() && palette.size() < 3) {
    throw Error(StrCat("bead layout: expected a palette of at least 3 colours, got ", palette.size()));
  }
}

std::vector<PaletteColour> DefaultPalette() {
  return {{"blue", {30, 70, 230}}, {"green", {30, 190, 60}}, {"yellow", {240, 210, 20}},
          {"magenta", {220, 30, 200}}};
}

std::vector<VirtualBead> PlaceBeads(const VirtualFace& face, const BeadLayoutOptions& options) {
  options.Check();
  const std::vector<Eigen::Vector3d> normals = face.rest_mesh().VertexNormals();
  const std::vector<BeadLine> lines = DefaultLines();
  const std::vector<int> counts = ShareCounts(lines, options.num_beads);
  std::vector<VirtualBead> beads;
  for (size_t l = 0; l < lines.size(); ++l) {
    for (int i = 0; i < counts[l]; ++i) {
      const Eigen::Vector2d xy = lines[l].at(Spread(i, counts[l]));
      const std::optional<VirtualFace::RayHit> hit =
          face.CastRay(Eigen::Vector3d(xy.x(), xy.y(), 0.2), Eigen::Vector3d(0, 0, -1));
      VirtualBead bead = Attach(face, hit ? *hit : NearestSkinVertex(face, xy), normals, options.radius_m);
      bead.name = StrCat(lines[l].name, "_", i + 1);
      bead.region = lines[l].region(xy);
      beads.push_back(bead);
    }
  }
  const std::vector<RigidSpot> spots = RigidSpots();
  for (int i = 0; i < options.num_rigid; ++i) {
    const RigidSpot& spot = spots[i];
    const std::optional<VirtualFace::RayHit> hit = face.CastRay(spot.origin, spot.direction);
    if (!hit) throw InternalError(StrCat("bead layout: rigid spot ", spot.name, " misses the face"));
    VirtualBead bead = Attach(face, *hit, normals, options.radius_m);
    bead.name = spot.name;
    bead.region = spot.region;
    bead.rigid = true;
    beads.push_back(bead);
  }
  for (size_t i = 0; i < beads.size(); ++i) beads[i].id = StrCat("b", i < 100 ? "0" : "", i < 10 ? "0" : "", i);
  // Colours: greedy farthest-same-colour, then two refinement sweeps.
  const std::vector<PaletteColour> palette = options.palette.empty() ? DefaultPalette() : options.palette;
  std::vector<int> colour(beads.size(), -1);
  auto nearest_same = [&](size_t i, int c) {
    double best = std::numeric_limits<double>::infinity();
    for (size_t j = 0; j < beads.size(); ++j) {
      if (j != i && colour[j] == c) best = std::min(best, (beads[j].rest_centre - beads[i].rest_centre).norm());
    }
    return best;
  };
  for (int sweep = 0; sweep < 3; ++sweep) {
    for (size_t i = 0; i < beads.size(); ++i) {
      int best_c = 0;
      double best_d = -1;
      for (int c = 0; c < static_cast<int>(palette.size()); ++c) {
        const double d = nearest_same(i, c);
        if (d > best_d + 1e-12) {
          best_d = d;
          best_c = c;
        }
      }
      colour[i] = best_c;
    }
  }
  for (size_t i = 0; i < beads.size(); ++i) beads[i].colour = palette[colour[i]].name;
  return beads;
}

Eigen::Vector3d BeadCentre(const VirtualBead& bead, const TriangleMesh& rest_mesh,
                           const std::vector<Eigen::Vector3d>& vertices,
                           const std::vector<Eigen::Vector3d>& normals, double radius_m) {
  if (bead.rigid) return bead.rest_centre;
  const auto& tri = rest_mesh.triangles[bead.triangle];
  Eigen::Vector3d p = Eigen::Vector3d::Zero();
  Eigen::Vector3d n = Eigen::Vector3d::Zero();
  for (int k = 0; k < 3; ++k) {
    p += bead.barycentric[k] * vertices[tri[k]];
    n += bead.barycentric[k] * normals[tri[k]];
  }
  return p + radius_m * n.normalized();
}

}  // namespace facework
