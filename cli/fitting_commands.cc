// facework fit / pca / analyze: head pose and the generic mesh fitted to the
// speaker, the guided-PCA articulatory model, model-based tracking.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <numeric>

#include "capture/calibration_io.h"
#include "capture/detection_io.h"
#include "capture/marker_set.h"
#include "capture/session.h"
#include "capture/session_tracking.h"
#include "cli/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "fitting/articulatory_model.h"
#include "fitting/candide_model.h"
#include "fitting/guided_pca.h"
#include "fitting/head_pose.h"
#include "fitting/mesh_fitting.h"
#include "fitting/model_tracking.h"
#include "samples/embedded_data.h"
#include "segmentation/phone_classes.h"
#include "segmentation/tier_io.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

MarkerSet ReadStep(const fs::path& stem, const char* step) {
  if (!fs::exists(fs::path(stem.string() + ".ftraj"))) {
    throw Error(StrCat(stem.string(), ".ftraj: missing; expected the output of `facework ", step, "`"));
  }
  return ReadMarkerSetBinary(stem);
}

TriangleMesh GenericMesh(const std::string& path) {
  if (path.empty()) return ParseObj(EmbeddedFile("canonical_face_model.obj"), "canonical_face_model.obj");
  if (fs::path(path).extension() == ".wfm") return ReadCandideWfm(path).mesh;
  return ReadObj(path);
}

// The neutral frame of the fit: among the frames with the most beads, the
// one nearest the mean shape of those beads over the frames where they are.
int64_t NeutralFrame(const MarkerSet& in_head) {
  int most = 0;
  std::vector<int> count(static_cast<size_t>(in_head.num_frames()), 0);
  for (int64_t f = 0; f < in_head.num_frames(); ++f) {
    for (int m = 0; m < in_head.num_markers(); ++m) count[static_cast<size_t>(f)] += in_head.IsValid(f, m);
    most = std::max(most, count[static_cast<size_t>(f)]);
  }
  if (most < 4) throw Error("fit: no frame has 4 beads in the head frame; expected the output of `facework fill`");
  std::vector<Eigen::Vector3d> mean(static_cast<size_t>(in_head.num_markers()), Eigen::Vector3d::Zero());
  std::vector<int> seen(mean.size(), 0);
  for (int64_t f = 0; f < in_head.num_frames(); ++f) {
    for (int m = 0; m < in_head.num_markers(); ++m) {
      if (in_head.IsValid(f, m)) mean[static_cast<size_t>(m)] += in_head.Position(f, m), ++seen[static_cast<size_t>(m)];
    }
  }
  int64_t best = -1;
  double best_d = INFINITY;
  for (int64_t f = 0; f < in_head.num_frames(); ++f) {
    if (count[static_cast<size_t>(f)] < most) continue;
    double d = 0;
    for (int m = 0; m < in_head.num_markers(); ++m) {
      if (in_head.IsValid(f, m)) d += (in_head.Position(f, m) - mean[static_cast<size_t>(m)] / seen[static_cast<size_t>(m)]).squaredNorm();
    }
    if (d < best_d) best_d = d, best = f;
  }
  return best;
}

}  // namespace

void RunFit(const CommonOptions& options, const FitFlags& flags) {
  const Session session = LoadSession(options.session);
  const fs::path out = OutputDir(options, session);
  const MarkerSet measured = ReadStep(out / "beads_3d", "triangulate");
  const MarkerSet filled = ReadStep(out / "beads_3d_filled", "fill");
  std::vector<int> rigid;
  std::vector<std::optional<std::array<double, 3>>> nominal;
  for (const BeadSpec& b : session.beads) {
    if (b.rigid) rigid.push_back(measured.FindMarker(b.id));
    nominal.push_back(b.nominal_m);
  }
  const HeadPoseTrack pose = EstimateHeadPose(measured, rigid, HeadPoseOptions{});
  WriteTrajectoryBinary(HeadPoseTrajectory(pose, measured.positions.time_base()), out / "head_pose.ftraj");
  const MarkerSet in_head = ToHeadFrame(filled, pose);
  WriteMarkerSetBinary(in_head, out / "beads_head");

  // The generic mesh, fitted in the gluing chart's axes, stored in the head frame.
  const int64_t neutral = NeutralFrame(in_head);
  std::vector<Eigen::Vector3d> beads;
  for (int m = 0; m < in_head.num_markers(); ++m) {
    beads.push_back(in_head.IsValid(neutral, m) ? in_head.Position(neutral, m) : Eigen::Vector3d::Constant(NAN));
  }
  const std::optional<Rigid3d> chart = ChartFromBeads(beads, nominal);
  if (!chart) {
    throw Error(StrCat(options.session, "/session.json: fewer than 3 beads with \"nominal_m\"; expected the gluing "
                                        "chart, which gives the generic mesh its place on the face"));
  }
  for (Eigen::Vector3d& x : beads) x = *chart * x;
  const MeshFitOptions mesh_options;
  const MeshFit fit = TransformMeshFit(FitMeshToBeads(GenericMesh(flags.mesh), beads, mesh_options), chart->Inverse());
  WriteMeshFit(fit, in_head.labels, out / "mesh_fit.json");
  WriteObj(fit.mesh, out / "face_fitted.obj");
  double sum = 0;
  int n = 0;
  for (size_t b = 0; b < fit.residual_m.size(); ++b) {
    const BeadSpec& spec = session.beads[b];
    if (spec.rigid || spec.region == "throat" || !std::isfinite(fit.residual_m[b])) continue;
    sum += fit.residual_m[b] * fit.residual_m[b];
    ++n;
  }
  Say(options, StrCat("fit: head pose in ", pose.world_from_head.size() - pose.num_flagged(), " of ",
                      pose.world_from_head.size(), " frames (", pose.num_flagged(), " flagged); mesh fitted on frame ",
                      neutral, ", face-bead residual RMS ", Fixed(1000 * std::sqrt(sum / std::max(n, 1)), 3),
                      " mm over ", n, " beads -> ", (out / "mesh_fit.json").string()));
}

void RunPca(const CommonOptions& options, const PcaFlags& flags) {
  const Session session = LoadSession(options.session);
  const fs::path out = OutputDir(options, session);
  const MarkerSet in_head = ReadStep(out / "beads_head", "fit");
  const std::vector<GuidedPcaStep> recipe =
      flags.recipe.empty() ? DefaultGuidedPcaRecipe(session.beads) : ReadGuidedPcaRecipe(flags.recipe, session.beads);
  std::vector<std::string> frame_class;
  if (!flags.phones.empty()) {
    // Each frame's phone class from the utterances' acoustic labels (first interval tier).
    const PhoneClassMap classes = ReadPhoneClasses(flags.phones);
    frame_class.assign(static_cast<size_t>(in_head.num_frames()), "");
    const TimeBase& tb = in_head.positions.time_base();
    for (const Utterance& u : session.utterances) {
      const TierDocument doc = ReadTiers(session.Resolve(u.labels));
      for (size_t t = 0; t < doc.num_tiers(); ++t) {
        if (!doc.IsIntervalTier(t)) continue;
        for (const Interval& i : doc.interval_tier(t).intervals()) {
          const auto c = classes.find(i.label);
          for (int64_t f = std::max<int64_t>(0, tb.CeilFrame(i.start_s));
               f < std::min(in_head.num_frames(), tb.CeilFrame(i.end_s)); ++f) {
            frame_class[static_cast<size_t>(f)] = c == classes.end() ? "" : c->second;
          }
        }
        break;
      }
    }
  }
  ArticulatoryModel model = LearnArticulatoryModel(in_head, recipe, frame_class);
  const fs::path mesh_fit = out / "mesh_fit.json";
  if (fs::exists(mesh_fit)) {
    std::vector<std::string> ids;
    const MeshFit fit = ReadMeshFit(mesh_fit, &ids);
    if (ids != model.bead_ids) {
      throw Error(StrCat(mesh_fit.string(), ": its beads differ from ", (out / "beads_head.ftraj").string(),
                         "'s; expected the fit of the same beads (run `facework fit` again)"));
    }
    model.mesh = MakeMeshModel(fit, MeshFitOptions{}, model);
  }
  WriteArticulatoryModel(model, out / "model.json");
  std::string summary;
  for (int k = 0; k < model.num_parameters(); ++k) {
    summary += StrCat(k ? ", " : "", model.pca.names[k], " ", Fixed(100 * model.pca.variance_explained[k], 1), " %");
  }
  // The beads the model trusts least (ArticulatoryModel::bead_weight: a
  // quarter or less is a residual twice the typical bead's): a user may want
  // to look at how they were measured.
  constexpr double kLowWeight = 0.25;
  std::vector<int> order(static_cast<size_t>(model.num_beads()));
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return model.BeadWeight(a) < model.BeadWeight(b); });
  std::string least;
  for (size_t i = 0; i < std::min<size_t>(3, order.size()) && model.BeadWeight(order[i]) <= kLowWeight; ++i) {
    const int m = order[i];
    char weight[32];
    std::snprintf(weight, sizeof(weight), "%.2g", model.BeadWeight(m));
    least += StrCat(i ? ", " : "", model.bead_ids[static_cast<size_t>(m)], " ", weight);
  }
  Say(options, StrCat("pca: ", model.num_parameters(), " parameters from ", model.training_frames, " frames (",
                      summary, ")", model.mesh ? ", with the fitted mesh" : "",
                      least.empty() ? "" : StrCat("; beads weighing least ", least), " -> ",
                      (out / "model.json").string()));
}

void RunAnalyze(const CommonOptions& options, const AnalyzeFlags& flags) {
  const Session session = LoadSession(options.session);
  const fs::path out = OutputDir(options, session);
  const fs::path model_path = out / "model.json";
  if (!fs::exists(model_path)) throw Error(StrCat(model_path.string(), ": missing; expected the output of `facework pca`"));
  const ArticulatoryModel model = ReadArticulatoryModel(model_path);
  const Calibration calibration = ReadCalibration(CalibrationPath(options, session));
  const std::vector<Camera> cameras = SessionCameras(session, calibration, "calibration");
  std::vector<int> colour;
  for (const std::string& id : model.bead_ids) {
    const int b = session.BeadIndex(id);
    if (b < 0) throw Error(StrCat(model_path.string(), ": bead ", Quote(id), " is not in the session"));
    colour.push_back(session.PaletteIndex(session.beads[static_cast<size_t>(b)].colour));
  }
  // The detections are read a frame at a time as the runs need them.
  std::vector<DetectionFile> detection_files;
  for (const SessionCamera& c : session.cameras) {
    const fs::path path = out / "tracks" / (c.id + ".fdet");
    if (!fs::exists(path)) throw Error(StrCat(path.string(), ": missing; expected the output of `facework track`"));
    detection_files.emplace_back(path);
    if (detection_files.back().num_colours() != static_cast<int>(session.palette.size())) {
      throw Error(StrCat(path.string(), ": ", detection_files.back().num_colours(), " colours; expected the ",
                         session.palette.size(), " of the session's palette (run `facework track` again)"));
    }
  }
  const FrameDetections detections = [&](int camera, int64_t frame, std::vector<BeadDetection>* found) {
    return detection_files[static_cast<size_t>(camera)].Read(frame, found);
  };
  const MarkerSet in_head = ReadStep(out / "beads_head", "fit");
  if (in_head.labels != model.bead_ids) {
    throw Error(StrCat(model_path.string(), ": its beads differ from ", (out / "beads_head.ftraj").string(),
                       "'s; expected the model of the same beads (run `facework pca` again)"));
  }
  const Trajectory pose = ReadTrajectoryBinary(out / "head_pose.ftraj");
  const Eigen::MatrixXd start_params = FitParametersToBeads(model, in_head);
  // A run per utterance (and one from the session's first usable frame):
  // each starts from the beads' own parameters and head pose, so the runs
  // are independent and go on --threads threads.
  const TimeBase& time_base = in_head.positions.time_base();
  std::vector<int64_t> run_begins;
  for (const Utterance& u : session.utterances) run_begins.push_back(time_base.CeilFrame(u.start_s));
  const std::vector<ModelStart> starts = RunStarts(
      run_begins, in_head.num_frames(), [&](int64_t f) { return PoseInTrajectory(pose, f); }, start_params);
  if (starts.empty()) throw Error(StrCat((out / "head_pose.ftraj").string(), ": no frame with a head pose to start from"));
  StepJob step(options);
  ModelTrackingOptions tracking;
  tracking.num_threads = options.threads;
  const std::vector<ModelFrame> frames = TrackModelOverFrames(model, cameras, colour, detections, in_head.num_frames(),
                                                              starts, tracking, step.job());
  step.Finish();
  const Trajectory params = ModelParameterTrajectory(model, frames, time_base);
  const fs::path folder = out / "articulation";
  CreateFolders(folder);
  WriteTrajectoryBinary(params, folder / "session.ftraj");
  WriteTrajectoryCsv(params, folder / "session.csv");
  WriteTrajectoryBinary(ModelPoseTrajectory(frames, time_base), folder / "head_pose.ftraj");
  for (const Utterance& u : session.utterances) {
    const int64_t begin = std::max<int64_t>(0, time_base.CeilFrame(u.start_s));
    const int64_t end = std::min(params.num_frames(), time_base.CeilFrame(u.end_s));
    if (end <= begin) continue;
    const Trajectory slice = params.Slice(begin, end);
    WriteTrajectoryBinary(slice, folder / (u.id + ".ftraj"));
    WriteTrajectoryCsv(slice, folder / (u.id + ".csv"));
  }
  int64_t fitted = 0;
  double rms = 0;
  for (const ModelFrame& f : frames) fitted += f.fitted, rms += f.fitted ? f.rms_px * f.rms_px : 0;
  if (model.mesh && !flags.no_meshes) {
    const fs::path meshes = out / "mesh";
    CreateFolders(meshes);
    char name[32];
    for (size_t f = 0; f < frames.size(); ++f) {
      std::snprintf(name, sizeof(name), "frame_%06zu.obj", f);
      WriteObj(model.mesh->At(frames[f].params), meshes / name);
    }
  }
  Say(options, StrCat("analyze: ", fitted, " of ", frames.size(), " frames fitted to the 2-D detections, RMS ",
                      Fixed(std::sqrt(rms / std::max<int64_t>(fitted, 1)), 3), " px -> ", folder.string()));
}

void AddFittingCommands(CLI::App* app) {
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<FitFlags>();
    CLI::App* fit = app->add_subcommand(
        "fit", "Head pose from the rigid beads, every bead in the head frame, and the generic face mesh fitted to the "
               "speaker (similarity + regularised deformation)");
    AddCommonOptions(fit, options.get(), true);
    fit->add_option("--mesh", flags->mesh, "Generic mesh (.obj or CANDIDE .wfm; default MediaPipe's canonical face)");
    fit->callback([options, flags]() { RunFit(*options, *flags); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<PcaFlags>();
    CLI::App* pca = app->add_subcommand("pca", "The guided-PCA articulatory model of the head-frame beads");
    AddCommonOptions(pca, options.get(), true);
    pca->add_option("--recipe", flags->recipe, "Recipe file (JSON; default: jaw, lips, throat by regions)");
    pca->add_option("--phones", flags->phones, "Phone-set JSON with classes, for recipes that select frames by class");
    pca->callback([options, flags]() { RunPca(*options, *flags); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<AnalyzeFlags>();
    CLI::App* analyze = app->add_subcommand(
        "analyze", "Model-based tracking: head pose and articulatory parameters fitted to the 2-D detections");
    AddCommonOptions(analyze, options.get(), true);
    analyze->add_flag("--no-meshes", flags->no_meshes, "Do not write the fitted mesh of every frame (mesh/*.obj)");
    analyze->callback([options, flags]() { RunAnalyze(*options, *flags); });
  }
}

}  // namespace facework
