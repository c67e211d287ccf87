// Evaluates the fit of a generic face mesh to the speaker's beads (issue 5,
// part 3), in one process, beside its baseline (the similarity alone, no
// deformation): per-bead residuals [mm] on the lower-face beads (lips, lip
// corners, inner lips, chin, jaw, cheeks) on a neutral frame (the complete
// frame whose articulatory parameters are nearest zero, i.e. the model's
// mean) and on viseme frames (each parameter's extreme), for each generic
// mesh given, with the smoothness of the deformation. The beads are the
// pipeline's triangulated, filled beads in the head frame (run `facework run`
// on the session first), turned into the gluing chart's axes.
//   bench_mesh_fit_eval --session DIR [--mesh FILE.obj|FILE.wfm ...]
// Without --mesh: MediaPipe's canonical face (the copy built into samples/).
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <string>

#include "core/quantile.h"
#include "bench/timing.h"
#include "capture/marker_set.h"
#include "capture/session.h"
#include "core/error.h"
#include "fitting/articulatory_model.h"
#include "fitting/candide_model.h"
#include "fitting/face_mesh.h"
#include "fitting/head_pose.h"
#include "fitting/mesh_fitting.h"
#include "samples/embedded_data.h"

namespace fs = std::filesystem;
using namespace facework;

namespace {

TriangleMesh LoadMesh(const fs::path& path) {
  if (path == "canonical_face_model.obj") return ParseObj(EmbeddedFile("canonical_face_model.obj"), path.string());
  if (path.extension() == ".wfm") return ReadCandideWfm(path).mesh;
  return ReadObj(path);
}

struct Stats {
  double rms = 0, max = 0;
  int n = 0;
};

Stats Summarise(const std::vector<double>& residual_m, const std::vector<bool>& lower) {
  Stats s;
  double sum = 0;
  for (size_t b = 0; b < residual_m.size(); ++b) {
    if (!lower[b] || !std::isfinite(residual_m[b])) continue;
    sum += residual_m[b] * residual_m[b];
    s.max = std::max(s.max, residual_m[b]);
    ++s.n;
  }
  s.rms = s.n ? std::sqrt(sum / s.n) : NAN;
  return s;
}

}  // namespace

int main(int argc, char** argv) {
  fs::path session_dir;
  std::vector<fs::path> meshes;
  MeshFitOptions options;
  for (int i = 1; i + 1 < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--session") session_dir = argv[++i];
    if (a == "--mesh") meshes.push_back(argv[++i]);
    if (a == "--smoothness") options.smoothness = std::stod(argv[++i]);
    if (a == "--stiffness") options.stiffness = std::stod(argv[++i]);
    if (a == "--huber-mm") options.huber_m = 1e-3 * std::stod(argv[++i]);
    if (a == "--rounds") options.attachment_rounds = std::stoi(argv[++i]);
    if (a == "--subdivisions") options.subdivisions = std::stoi(argv[++i]);
  }
  if (session_dir.empty()) {
    std::fprintf(stderr, "usage: bench_mesh_fit_eval --session DIR [--mesh FILE ...] (after `facework run DIR`)\n");
    return 2;
  }
  if (meshes.empty()) meshes.push_back("canonical_face_model.obj");
  try {
    const Session session = LoadSession(session_dir);
    const MarkerSet measured = ReadMarkerSetBinary(session.DerivedDir() / "beads_3d");
    const MarkerSet filled = ReadMarkerSetBinary(session.DerivedDir() / "beads_3d_filled");
    std::vector<int> rigid;
    std::vector<bool> lower;
    std::vector<std::optional<std::array<double, 3>>> nominal;
    for (const BeadSpec& b : session.beads) {
      if (b.rigid) rigid.push_back(measured.FindMarker(b.id));
      lower.push_back(!b.rigid && b.region != "throat" && b.region != "forehead" && b.region != "nose" &&
                      b.region != "temple");
      nominal.push_back(b.nominal_m);
    }
    const HeadPoseTrack pose = EstimateHeadPose(measured, rigid, HeadPoseOptions{});
    const MarkerSet in_head = ToHeadFrame(filled, pose);
    const ArticulatoryModel model = LearnArticulatoryModel(in_head, DefaultGuidedPcaRecipe(session.beads));
    const Eigen::MatrixXd a = FitParametersToBeads(model, in_head);
    std::vector<int64_t> complete;
    CompleteFrames(in_head, &complete);
    int64_t neutral = complete[0];
    for (int64_t f : complete) {
      if (a.row(f).norm() < a.row(neutral).norm()) neutral = f;
    }
    std::vector<std::pair<std::string, int64_t>> visemes;
    for (int k = 0; k < model.num_parameters(); ++k) {
      int64_t best = complete[0];
      for (int64_t f : complete) {
        if (a(f, k) > a(best, k)) best = f;
      }
      visemes.emplace_back("max " + model.pca.names[k], best);
    }
    const auto frame_beads = [&](int64_t f) {
      std::vector<Eigen::Vector3d> x;
      for (int m = 0; m < in_head.num_markers(); ++m) x.push_back(in_head.Position(f, m));
      return x;
    };
    const std::optional<Rigid3d> chart = ChartFromBeads(frame_beads(neutral), nominal);
    if (!chart) throw Error("mesh fit eval: the session has no gluing chart (nominal_m) to give the mesh's axes");
    const auto in_chart = [&](int64_t f) {
      std::vector<Eigen::Vector3d> x = frame_beads(f);
      for (Eigen::Vector3d& p : x) p = *chart * p;
      return x;
    };
    int num_lower = 0;
    for (bool l : lower) num_lower += l;
    std::printf("mesh fitting on %s: neutral frame %lld, %d lower-face beads of %zu\n", session_dir.c_str(),
                static_cast<long long>(neutral), num_lower, lower.size());
    for (const fs::path& path : meshes) {
      const TriangleMesh generic = LoadMesh(path);
      MeshFit fit;
      const double seconds = SecondsOf([&] { fit = FitMeshToBeads(generic, in_chart(neutral), options); });
      const Stats sim = Summarise(fit.similarity_residual_m, lower);
      const Stats def = Summarise(fit.residual_m, lower);
      double edge = 0;
      for (const auto& t : fit.mesh.triangles) edge += (fit.mesh.vertices[t[0]] - fit.mesh.vertices[t[1]]).norm();
      edge /= fit.mesh.num_triangles();
      std::printf("  %s (%d vertices, %d triangles): scale %.5f, %d of %d lower-face beads attached, %.2f s\n",
                  path.filename().c_str(), generic.num_vertices(), generic.num_triangles(), fit.scale, def.n,
                  num_lower, seconds);
      std::printf("    %-34s %9s %9s\n", "lower-face residual [mm]", "RMS", "max");
      std::printf("    %-34s %9.3f %9.3f\n", "similarity only (baseline)", 1000 * sim.rms, 1000 * sim.max);
      std::printf("    %-34s %9.3f %9.3f   target RMS < 0.5  %s\n", "similarity + deformation, neutral", 1000 * def.rms,
                  1000 * def.max, def.rms < 0.0005 ? "pass" : "FAIL");
      const MeshDeformer deformer(fit, options);
      const std::vector<Eigen::Vector3d> neutral_beads = in_chart(neutral);
      for (const auto& [name, f] : visemes) {
        const std::vector<Eigen::Vector3d> target = in_chart(f);
        // Displacements from the fitted attachment points (the neutral fit's residual included).
        std::vector<Eigen::Vector3d> from_fit(target.size());
        for (size_t b = 0; b < target.size(); ++b) {
          from_fit[b] = fit.attachments[b].triangle < 0
                            ? Eigen::Vector3d::Constant(NAN)
                            : Eigen::Vector3d(target[b] - (fit.mesh.PointAt(fit.attachments[b].triangle,
                                                                            fit.attachments[b].barycentric) +
                                                           options.bead_radius_m *
                                                               fit.mesh.TriangleNormal(fit.attachments[b].triangle)));
        }
        const Eigen::MatrixXd offsets = deformer.Offsets(from_fit);
        const Stats s = Summarise(deformer.Residuals(offsets, target), lower);
        std::printf("    %-34s %9.3f %9.3f   (frame %lld)\n", ("viseme: " + name).c_str(), 1000 * s.rms, 1000 * s.max,
                    static_cast<long long>(f));
      }
      const double ratio = fit.max_laplacian_m / edge;
      std::printf("    smoothness: max |d_v - mean of neighbours| %.3f mm = %.2f mean edges (%.2f mm; bound 0.5: %s), "
                  "max offset %.2f mm\n",
                  1000 * fit.max_laplacian_m, ratio, 1000 * edge, ratio <= 0.5 ? "pass" : "FAIL", 1000 * fit.max_offset_m);
    }
  } catch (const Error& e) {
    std::fprintf(stderr, "bench_mesh_fit_eval: %s\n", e.what());
    return 1;
  }
  return 0;
}
