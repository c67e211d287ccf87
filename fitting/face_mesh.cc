#include "fitting/face_mesh.h"

#include <charconv>
#include <cmath>
#include <map>
#include <sstream>

#include <Eigen/Geometry>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

bool ParseNumber(const std::string& token, double* value) {
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end && std::isfinite(*value);
}

bool ParseIndex(const std::string& token, long* value) {
  const char* end = token.data() + token.size();
  const auto result = std::from_chars(token.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

}  // namespace

std::vector<Eigen::Vector3d> TriangleMesh::VertexNormals() const {
  std::vector<Eigen::Vector3d> normals(vertices.size(), Eigen::Vector3d::Zero());
  for (const auto& t : triangles) {
    // The cross product's length is twice the area: area weighting for free.
    const Eigen::Vector3d n =
        (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
    for (const int v : t) normals[v] += n;
  }
  for (Eigen::Vector3d& n : normals) {
    const double norm = n.norm();
    if (norm > 0) n /= norm;
  }
  return normals;
}

Eigen::Vector3d TriangleMesh::TriangleNormal(int triangle) const {
  const auto& t = triangles[triangle];
  const Eigen::Vector3d n = (vertices[t[1]] - vertices[t[0]]).cross(vertices[t[2]] - vertices[t[0]]);
  const double norm = n.norm();
  return norm > 0 ? Eigen::Vector3d(n / norm) : Eigen::Vector3d::Zero();
}

Eigen::Vector3d TriangleMesh::PointAt(int triangle, const Eigen::Vector3d& b) const {
  const auto& t = triangles[triangle];
  return b[0] * vertices[t[0]] + b[1] * vertices[t[1]] + b[2] * vertices[t[2]];
}

std::vector<std::vector<int>> TriangleMesh::BoundaryLoops() const {
  // Directed boundary edges: an edge (a, b) whose reverse (b, a) is unused.
  std::map<std::pair<int, int>, int> edge_count;
  for (const auto& t : triangles) {
    for (int i = 0; i < 3; ++i) edge_count[{t[i], t[(i + 1) % 3]}]++;
  }
  std::map<int, int> next;
  for (const auto& [edge, count] : edge_count) {
    if (!edge_count.count({edge.second, edge.first})) next[edge.first] = edge.second;
  }
  std::vector<std::vector<int>> loops;
  while (!next.empty()) {
    std::vector<int> loop;
    int v = next.begin()->first;
    while (next.count(v)) {
      loop.push_back(v);
      const int n = next[v];
      next.erase(v);
      v = n;
    }
    loops.push_back(loop);
  }
  return loops;
}

Eigen::Vector3d TriangleMesh::MinCorner() const {
  Eigen::Vector3d m = Eigen::Vector3d::Constant(INFINITY);
  for (const auto& v : vertices) m = m.cwiseMin(v);
  return m;
}

Eigen::Vector3d TriangleMesh::MaxCorner() const {
  Eigen::Vector3d m = Eigen::Vector3d::Constant(-INFINITY);
  for (const auto& v : vertices) m = m.cwiseMax(v);
  return m;
}

void TriangleMesh::Check(const std::string& name) const {
  for (size_t i = 0; i < vertices.size(); ++i) {
    if (!vertices[i].allFinite()) throw Error(StrCat(name, ": vertex ", i, " is not finite"));
  }
  for (size_t i = 0; i < triangles.size(); ++i) {
    for (const int v : triangles[i]) {
      if (v < 0 || v >= num_vertices()) {
        throw Error(StrCat(name, ": triangle ", i, " uses vertex ", v, " of ", num_vertices()));
      }
    }
  }
  if (!uvs.empty() && uvs.size() != vertices.size()) {
    throw Error(StrCat(name, ": ", uvs.size(), " texture coordinates for ", vertices.size(),
                       " vertices"));
  }
}

TriangleMesh SubdivideMidpoint(const TriangleMesh& mesh) {
  TriangleMesh out = mesh;
  out.triangles.clear();
  std::map<std::pair<int, int>, int> midpoint;
  const auto mid = [&](int a, int b) {
    const std::pair<int, int> key(std::min(a, b), std::max(a, b));
    const auto it = midpoint.find(key);
    if (it != midpoint.end()) return it->second;
    const int index = static_cast<int>(out.vertices.size());
    out.vertices.push_back(0.5 * (mesh.vertices[static_cast<size_t>(a)] + mesh.vertices[static_cast<size_t>(b)]));
    if (!mesh.uvs.empty()) out.uvs.push_back(0.5 * (mesh.uvs[static_cast<size_t>(a)] + mesh.uvs[static_cast<size_t>(b)]));
    midpoint.emplace(key, index);
    return index;
  };
  for (const auto& t : mesh.triangles) {
    const int ab = mid(t[0], t[1]), bc = mid(t[1], t[2]), ca = mid(t[2], t[0]);
    out.triangles.push_back({t[0], ab, ca});
    out.triangles.push_back({ab, t[1], bc});
    out.triangles.push_back({ca, bc, t[2]});
    out.triangles.push_back({ab, bc, ca});
  }
  return out;
}

TriangleMesh ReadObj(const std::filesystem::path& path) {
  return ParseObj(ReadFile(path), path.string());
}

TriangleMesh ParseObj(std::string_view text, const std::string& name) {
  std::istringstream in{std::string(text)};
  TriangleMesh mesh;
  std::vector<Eigen::Vector2d> texcoords;
  std::vector<int> vertex_uv;  // per vertex: index into texcoords, or -1
  std::string line;
  int line_number = 0;
  auto fail = [&](const std::string& what) {
    throw Error(StrCat(name, ":", line_number, ": ", what));
  };
  while (std::getline(in, line)) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    std::istringstream fields(line);
    std::string tag;
    if (!(fields >> tag) || tag[0] == '#') continue;
    if (tag == "v" || tag == "vt") {
      const int n = tag == "v" ? 3 : 2;
      double x[3] = {0, 0, 0};
      for (int i = 0; i < n; ++i) {
        std::string token;
        if (!(fields >> token) || !ParseNumber(token, &x[i])) {
          fail(StrCat("expected ", n, " finite numbers after \"", tag, "\""));
        }
      }
      if (tag == "v") {
        mesh.vertices.emplace_back(x[0], x[1], x[2]);
        vertex_uv.push_back(-1);
      } else {
        texcoords.emplace_back(x[0], x[1]);
      }
    } else if (tag == "f") {
      std::vector<int> polygon;
      std::string token;
      while (fields >> token) {
        const std::vector<std::string> parts = Split(token, '/');
        long v = 0;
        if (parts.empty() || !ParseIndex(parts[0], &v) || v == 0) {
          fail(StrCat("expected a vertex index in face element ", Quote(token)));
        }
        const long count = static_cast<long>(mesh.vertices.size());
        const long index = v > 0 ? v - 1 : count + v;
        if (index < 0 || index >= count) {
          fail(StrCat("vertex index ", v, " out of range (", count, " vertices so far)"));
        }
        if (parts.size() >= 2 && !parts[1].empty()) {
          long vt = 0;
          const long tcount = static_cast<long>(texcoords.size());
          if (!ParseIndex(parts[1], &vt) || vt == 0) fail(StrCat("bad texture index in ", Quote(token)));
          const long tindex = vt > 0 ? vt - 1 : tcount + vt;
          if (tindex < 0 || tindex >= tcount) fail(StrCat("texture index ", vt, " out of range"));
          if (vertex_uv[index] < 0) vertex_uv[index] = static_cast<int>(tindex);
        }
        polygon.push_back(static_cast<int>(index));
      }
      if (polygon.size() < 3) fail(StrCat("expected a face of at least 3 vertices, got ", polygon.size()));
      for (size_t i = 1; i + 1 < polygon.size(); ++i) {
        mesh.triangles.push_back({polygon[0], polygon[i], polygon[i + 1]});
      }
    }
  }
  if (mesh.vertices.empty()) throw Error(StrCat(name, ": no vertices (expected an OBJ mesh)"));
  bool any_uv = false;
  for (const int t : vertex_uv) any_uv = any_uv || t >= 0;
  if (any_uv) {
    for (const int t : vertex_uv) {
      mesh.uvs.push_back(t >= 0 ? texcoords[t] : Eigen::Vector2d::Zero());
    }
  }
  return mesh;
}

void WriteObj(const TriangleMesh& mesh, const std::filesystem::path& path) {
  std::ostringstream out;
  out << "# written by facework\n";
  for (const auto& v : mesh.vertices) {
    out << "v " << FormatDouble(v.x()) << " " << FormatDouble(v.y()) << " " << FormatDouble(v.z()) << "\n";
  }
  for (const auto& uv : mesh.uvs) out << "vt " << FormatDouble(uv.x()) << " " << FormatDouble(uv.y()) << "\n";
  const bool with_uv = !mesh.uvs.empty();
  for (const auto& t : mesh.triangles) {
    out << "f";
    for (const int v : t) {
      out << " " << v + 1;
      if (with_uv) out << "/" << v + 1;
    }
    out << "\n";
  }
  WriteFileAtomically(path, out.str());
}

}  // namespace facework
