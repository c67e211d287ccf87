#include "samples/session_generator.h"

#include <algorithm>
#include <cmath>
#include <memory>

#include <nlohmann/json.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/videoio.hpp>

#include "capture/calibration_io.h"
#include "capture/session.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/random.h"
#include "core/strings.h"
#include "core/trajectory.h"
#include "core/trajectory_io.h"
#include "segmentation/textgrid_io.h"
#include "samples/audio_synth.h"
#include "samples/board_footage.h"
#include "samples/espeak_voice.h"
#include "capture/board.h"
#include "samples/renderer.h"
#include "samples/truth_writer.h"
#include "samples/virtual_speaker.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

// Seed streams, so that adding a stream never changes another's numbers.
enum SeedStream : uint64_t {
  kStreamPhones = 1,
  kStreamUtterance,
  kStreamHead,
  kStreamSmile,
  kStreamRig,
  kStreamLook,
  kStreamBackdrop,
  kStreamFrameNoise,
  kStreamBoard,
  kStreamBoardNoise,
  kStreamAudio,
  kStreamTiming,
  kStreamNominal,
  kStreamClicks,
};

// One camera's video output: a video file or an image sequence.
class FrameSink {
 public:
  FrameSink(const fs::path& session_dir, const Camera& camera, const std::string& codec, double fps)
      : codec_(codec) {
    if (IsImageSequence(codec)) {
      folder_ = session_dir / "frames" / camera.id;
      CreateFolders(folder_);
      return;
    }
    file_ = std::make_unique<AtomicFile>(session_dir / "video" / (camera.id + ".avi"));
    const bool mjpg = codec == "mjpg";
    const int api = mjpg ? cv::CAP_OPENCV_MJPEG : cv::CAP_FFMPEG;
    const int fourcc = mjpg ? cv::VideoWriter::fourcc('M', 'J', 'P', 'G') : cv::VideoWriter::fourcc('F', 'F', 'V', '1');
    writer_.open(file_->temp_path().string(), api, fourcc, fps, cv::Size(camera.width, camera.height),
                 {cv::VIDEOWRITER_PROP_QUALITY, 95});
    if (!writer_.isOpened()) {
      throw Error(StrCat(file_->target().string(), ": OpenCV cannot write ", codec,
                         " video here (try --codec png)"));
    }
  }
  static bool IsImageSequence(const std::string& codec) { return codec == "png" || codec == "jpg"; }
  void Write(int64_t index, const cv::Mat& frame) {
    if (IsImageSequence(codec_)) {
      AtomicFile file(folder_ / StrCat(Pad(index), ".", codec_));
      const std::vector<int> params = codec_ == "png" ? std::vector<int>{cv::IMWRITE_PNG_COMPRESSION, 1}
                                                      : std::vector<int>{cv::IMWRITE_JPEG_QUALITY, 95};
      if (!cv::imwrite(file.temp_path().string(), frame, params)) {
        throw Error(StrCat(file.target().string(), ": cannot write image"));
      }
      file.Commit(/*durable=*/false);
    } else {
      writer_.write(frame);
    }
  }
  void Close() {
    if (file_) {
      writer_.release();
      file_->Commit();
    }
  }
  static std::string Pad(int64_t i) {
    char buffer[16];
    std::snprintf(buffer, sizeof(buffer), "%05d", static_cast<int>(i));
    return buffer;
  }

 private:
  std::string codec_;
  fs::path folder_;
  std::unique_ptr<AtomicFile> file_;
  cv::VideoWriter writer_;
};


}  // namespace

void SessionSynthOptions::Check() const {
  if (num_utterances < 1 || num_utterances > 500) {
    throw Error(StrCat("session: --utterances must be in [1, 500], got ", num_utterances));
  }
  if (!(fps >= 10 && fps <= 1000)) throw Error(StrCat("session: --fps must be in [10, 1000], got ", fps));
  if (board_poses < 4 || board_poses > 100) {
    throw Error(StrCat("session: board poses must be in [4, 100], got ", board_poses));
  }
  if (codec != "jpg" && codec != "mjpg" && codec != "ffv1" && codec != "png") {
    throw Error(StrCat("session: --codec must be jpg, png, mjpg or ffv1, got ", Quote(codec)));
  }
  if (!(exposure_s > 0 && exposure_s <= 1.0 / fps)) {
    throw Error(StrCat("session: exposure must be in (0, 1/fps] s, got ", exposure_s));
  }
  if (blur_samples < 1 || blur_samples > 16) {
    throw Error(StrCat("session: blur samples must be in [1, 16], got ", blur_samples));
  }
  if (audio_rate_hz < 8000 || audio_rate_hz > 96000) {
    throw Error(StrCat("session: audio rate must be in [8000, 96000] Hz, got ", audio_rate_hz));
  }
  if (!(nominal_scale > 0.5 && nominal_scale < 2.0 && nominal_jitter_m >= 0 && nominal_jitter_m < 0.01)) {
    throw Error(StrCat("session: nominal scale must be in (0.5, 2) and jitter in [0, 0.01) m, got ", nominal_scale,
                       " and ", nominal_jitter_m));
  }
  if (!(head_motion_scale >= 0 && head_motion_scale <= 5)) {
    throw Error(StrCat("session: head motion scale must be in [0, 5], got ", head_motion_scale));
  }
  rig.Check();
  beads.Check();
  utterance.Check();
}

SessionSynthSummary GenerateSession(const fs::path& out, const SessionSynthOptions& options, JobControl& job) {
  options.Check();
  // Configuration first, so that a bad file creates nothing.
  const GeneratorModels generator = LoadGeneratorModels(options.utterance);
  const SpeakerModel& speaker_model = generator.speaker;
  const LagModel& lag_model = generator.lags;
  const uint64_t seed = options.seed;
  const fs::path truth = out / "ground_truth";
  for (const char* dir : {"labels", "audio", "derived", "ground_truth/projections", "ground_truth/gestural"}) {
    CreateFolders(out / dir);
  }
  job.Begin("preparing the speaker", 0);
  const VirtualSpeaker speaker(options.beads);
  const std::vector<PaletteColour> palette =
      options.beads.palette.empty() ? DefaultPalette() : options.beads.palette;
  std::vector<std::array<float, 3>> albedo;
  for (const VirtualBead& b : speaker.beads()) {
    for (const PaletteColour& p : palette) {
      if (p.name == b.colour) albedo.push_back(LinearAlbedo(p));
    }
  }
  // The utterances, back to back on the session clock. Each is spoken by
  // espeak-ng when it can be, and its phone events give the acoustic
  // segmentation; otherwise the duration model times it and the formant
  // synthesiser voices it.
  std::vector<UtteranceScript> scripts;
  std::vector<std::vector<float>> voices;
  std::vector<bool> spoken_by_espeak;
  int audio_rate = 0;
  Rng phone_rng(DeriveSeed(seed, kStreamPhones));
  double clock = 0.0;
  for (int u = 0; u < options.num_utterances; ++u) {
    const std::vector<std::string> phones = GeneratePhoneString(&phone_rng, options.utterance);
    const std::string id = StrCat("utt", u < 9 ? "0" : "", u + 1);
    Rng timing(DeriveSeed(seed, kStreamTiming, u));
    std::vector<double> silences(phones.size(), 0.0);
    for (size_t i = 0; i < phones.size(); ++i) {
      if (phones[i] != "_") continue;
      silences[i] = (i == 0 || i + 1 == phones.size()) ? timing.Uniform(0.40, 0.65) : timing.Uniform(0.12, 0.25);
    }
    const double words_per_minute = 165.0 * std::exp(options.utterance.rate_sd * timing.Normal());
    std::optional<SpokenUtterance> spoken;
    if (options.espeak) spoken = SpeakFrench(phones, silences, words_per_minute);
    if (spoken && (audio_rate == 0 || audio_rate == spoken->sample_rate_hz)) {
      audio_rate = spoken->sample_rate_hz;
      scripts.push_back(BuildUtterance(phones, speaker_model, lag_model, seed, DeriveSeed(seed, kStreamUtterance, u),
                                       id, clock, options.utterance, spoken->durations_s));
      voices.push_back(std::move(spoken->samples));
      spoken_by_espeak.push_back(true);
    } else {
      scripts.push_back(BuildUtterance(phones, speaker_model, lag_model, seed, DeriveSeed(seed, kStreamUtterance, u),
                                       id, clock, options.utterance));
      voices.emplace_back();
      spoken_by_espeak.push_back(false);
    }
    clock = scripts.back().end_s;
  }
  if (audio_rate == 0) audio_rate = options.audio_rate_hz;
  const Performance performance(scripts, HeadMotion(DeriveSeed(seed, kStreamHead), clock, options.head_motion_scale),
                                SmileTrack(DeriveSeed(seed, kStreamSmile), clock));
  const std::vector<Camera> cameras = MakeCameraRig(options.rig, DeriveSeed(seed, kStreamRig));
  const int num_cameras = static_cast<int>(cameras.size());
  std::vector<std::unique_ptr<FaceRenderer>> renderers;
  for (int c = 0; c < num_cameras; ++c) {
    renderers.push_back(std::make_unique<FaceRenderer>(cameras[c], CameraLook::Random(DeriveSeed(seed, kStreamLook, c)),
                                                       DeriveSeed(seed, kStreamBackdrop, c)));
  }
  // Labels, audio and the phasing truth.
  Session session;
  session.name = out.filename().string();
  session.directory = fs::absolute(out);
  for (const UtteranceScript& s : scripts) {
    const std::string labels = StrCat("labels/", s.id, ".TextGrid");
    WriteTextGrid(AcousticTiers(s), out / labels);
    WriteTextGrid(TruthTiers(s), truth / "gestural" / (s.id + ".TextGrid"));
    session.utterances.push_back({s.id, s.start_s, s.end_s, labels});
  }
  WriteBoundaryTruthCsv(scripts, truth / "boundaries.csv");
  {
    std::vector<float> audio(static_cast<size_t>(std::ceil(clock * audio_rate)), 0.0f);
    nlohmann::json sources = {{"format", "facework-audio-truth"}, {"sample_rate_hz", audio_rate}};
    for (size_t u = 0; u < scripts.size(); ++u) {
      const std::vector<float> part = spoken_by_espeak[u]
                                          ? voices[u]
                                          : SynthesizeUtteranceAudio(scripts[u], audio_rate, DeriveSeed(seed, kStreamAudio, u));
      const auto at = static_cast<size_t>(std::llround(scripts[u].start_s * audio_rate));
      for (size_t i = 0; i < part.size() && at + i < audio.size(); ++i) audio[at + i] = part[i];
      sources["utterances"][scripts[u].id] = spoken_by_espeak[u] ? "espeak-ng" : "formant-synthesiser";
    }
    WriteWav(out / "audio" / "session.wav", audio, audio_rate);
    WriteFileAtomically(truth / "audio.json", sources.dump(1) + "\n");
    session.audio = "audio/session.wav";
  }
  // Calibration footage: every camera films every board pose.
  const BoardSpec board = DefaultCalibrationBoard();
  const std::vector<Rigid3d> board_poses = MakeBoardPoses(board, options.board_poses, DeriveSeed(seed, kStreamBoard));
  const double pattern_px_per_m = 8000.0;
  const cv::Mat pattern = DrawBoardPattern(board, pattern_px_per_m);
  std::vector<int> corners_in_view(static_cast<size_t>(num_cameras * options.board_poses));
  job.Begin("rendering calibration footage", num_cameras * options.board_poses);
  for (const Camera& camera : cameras) CreateFolders(out / "calibration" / camera.id);
  ParallelFor(0, num_cameras * options.board_poses, options.threads, [&](int64_t i) {
    const int c = static_cast<int>(i / options.board_poses), p = static_cast<int>(i % options.board_poses);
    cv::Mat image;
    RenderBoardView(*renderers[c], board, pattern, pattern_px_per_m, board_poses[p],
                    DeriveSeed(seed, kStreamBoardNoise, c, p), &image, &corners_in_view[i]);
    char name[32];
    std::snprintf(name, sizeof(name), "board_%02d.png", p);
    AtomicFile file(out / "calibration" / cameras[c].id / name);
    if (!cv::imwrite(file.temp_path().string(), image)) throw Error(StrCat(file.target().string(), ": cannot write image"));
    file.Commit();
    job.Advance();
  });
  session.calibration.board = board;
  for (const Camera& camera : cameras) {
    MediaSource footage;
    footage.kind = MediaSource::Kind::kImageSequence;
    footage.path = StrCat("calibration/", camera.id, "/board_%02d.png");
    footage.num_frames = options.board_poses;
    session.calibration.footage.emplace_back(camera.id, footage);
  }
  // The recording.
  const auto num_frames = static_cast<int64_t>(std::floor(clock * options.fps));
  const TimeBase time_base(options.fps, 0.0);
  const int num_beads = static_cast<int>(speaker.beads().size());
  std::vector<std::string> param_names(FaceParamNames().begin(), FaceParamNames().end());
  Trajectory params(time_base, param_names, num_frames);
  Trajectory head_pose(time_base, PoseChannelNames(), num_frames);
  Trajectory beads_world(time_base, BeadChannelNames(speaker.beads()), num_frames);
  Trajectory beads_head(time_base, BeadChannelNames(speaker.beads()), num_frames);
  std::vector<std::string> projection_names;
  for (const VirtualBead& b : speaker.beads()) {
    for (const char* s : {".u", ".v", ".visible"}) projection_names.push_back(b.id + s);
  }
  std::vector<Trajectory> projections(num_cameras, Trajectory(time_base, projection_names, num_frames));
  std::vector<std::unique_ptr<FrameSink>> sinks;
  for (const Camera& camera : cameras) {
    CreateFolders(out / (FrameSink::IsImageSequence(options.codec) ? "frames" : "video"));
    sinks.push_back(std::make_unique<FrameSink>(out, camera, options.codec, options.fps));
  }
  job.Begin("rendering frames", num_frames);
  const int threads = ResolveNumThreads(options.threads);
  const int64_t batch = 4 * threads;
  std::vector<std::vector<cv::Mat>> images(static_cast<size_t>(batch), std::vector<cv::Mat>(num_cameras));
  for (int64_t first = 0; first < num_frames; first += batch) {
    const int64_t count = std::min(batch, num_frames - first);
    ParallelFor(0, count, threads, [&](int64_t k) {
      const int64_t frame = first + k;
      const double t = time_base.SecondsAt(static_cast<double>(frame));
      const FaceParams p = performance.ParamsAt(t);
      const Rigid3d world_from_head = performance.WorldFromHead(t);
      FaceScene scene;
      scene.face = &speaker.face();
      scene.bead_albedo = albedo;
      scene.bead_radius_m = options.beads.radius_m;
      std::vector<Eigen::Vector3d> vertices, normals, centres;
      speaker.Pose(p, &vertices, &normals, &centres);
      for (int v = 0; v < static_cast<int>(vertices.size()); ++v) {
        scene.vertices.push_back(world_from_head * vertices[v]);
        scene.normals.push_back(world_from_head.rotation * normals[v]);
      }
      for (int s = 0; s < options.blur_samples; ++s) {
        const double ts = t + options.exposure_s * ((s + 0.5) / options.blur_samples - 0.5);
        const Rigid3d pose_s = performance.WorldFromHead(ts);
        std::vector<Eigen::Vector3d> at_s;
        speaker.Pose(performance.ParamsAt(ts), nullptr, nullptr, &at_s);
        for (Eigen::Vector3d& x : at_s) x = pose_s * x;
        scene.bead_centres.push_back(at_s);
      }
      // Ground truth at the frame time (mid-exposure).
      for (int i = 0; i < kNumFaceParams; ++i) params.Set(frame, i, p[i]);
      SetPose(frame, world_from_head, &head_pose);
      std::vector<Eigen::Vector3d> world(num_beads);
      for (int b = 0; b < num_beads; ++b) {
        world[b] = world_from_head * centres[b];
        for (int a = 0; a < 3; ++a) {
          beads_head.Set(frame, 3 * b + a, centres[b][a]);
          beads_world.Set(frame, 3 * b + a, world[b][a]);
        }
      }
      for (int c = 0; c < num_cameras; ++c) {
        std::vector<BeadView> views;
        renderers[c]->Render(scene, DeriveSeed(seed, kStreamFrameNoise, c, frame), &images[k][c], &views);
        for (int b = 0; b < num_beads; ++b) {
          const std::optional<Eigen::Vector2d> px = cameras[c].Project(world[b]);
          if (px) {
            projections[c].Set(frame, 3 * b, px->x());
            projections[c].Set(frame, 3 * b + 1, px->y());
          }
          projections[c].Set(frame, 3 * b + 2, views[b].visible_fraction);
        }
      }
      job.Advance();
    });
    ParallelFor(0, num_cameras, threads, [&](int64_t c) {
      for (int64_t k = 0; k < count; ++k) sinks[c]->Write(first + k, images[k][c]);
    });
  }
  for (auto& sink : sinks) sink->Close();
  // The session file, with what a real session holds.
  for (const Camera& camera : cameras) {
    SessionCamera sc;
    sc.id = camera.id;
    sc.fps = options.fps;
    sc.width = camera.width;
    sc.height = camera.height;
    if (FrameSink::IsImageSequence(options.codec)) {
      sc.footage.kind = MediaSource::Kind::kImageSequence;
      sc.footage.path = StrCat("frames/", camera.id, "/%05d.", options.codec);
      sc.footage.num_frames = num_frames;
    } else {
      sc.footage.kind = MediaSource::Kind::kVideo;
      sc.footage.path = StrCat("video/", camera.id, ".avi");
    }
    session.cameras.push_back(sc);
  }
  session.palette = palette;
  Rng nominal_rng(DeriveSeed(seed, kStreamNominal));
  for (const VirtualBead& b : speaker.beads()) {
    BeadSpec spec{b.id, b.name, b.colour, b.region, b.rigid, std::nullopt};
    std::array<double, 3> nominal{};
    for (int a = 0; a < 3; ++a) {
      nominal[a] = options.nominal_scale * b.rest_centre[a] + options.nominal_jitter_m * nominal_rng.Normal();
    }
    spec.nominal_m = nominal;
    session.beads.push_back(spec);
  }
  // Ground truth, apart.
  Calibration calibration;
  for (const Camera& camera : cameras) calibration.cameras.push_back({camera, std::nullopt, {}, std::nullopt});
  WriteCalibration(calibration, truth / "calibration.json");
  speaker.WriteBeadLayout(truth / "beads.json");
  WriteObj(speaker.face().rest_mesh(), truth / "face_rest.obj");
  WriteTrajectoryBinary(params, truth / "params.ftraj");
  WriteTrajectoryCsv(params, truth / "params.csv");
  WriteTrajectoryBinary(head_pose, truth / "head_pose.ftraj");
  WriteTrajectoryBinary(beads_world, truth / "beads_world.ftraj");
  WriteTrajectoryBinary(beads_head, truth / "beads_head.ftraj");
  for (int c = 0; c < num_cameras; ++c) {
    WriteTrajectoryBinary(projections[c], truth / "projections" / (cameras[c].id + ".ftraj"));
  }
  WriteFileAtomically(out / "labels" / "hand_labels.csv",
                      SimulatedHandLabelsCsv(session, projections, 0, DeriveSeed(seed, kStreamClicks)));
  nlohmann::json poses = {{"format", "facework-board-poses"}, {"format_version", 1}};
  poses["poses"] = nlohmann::json::array();
  for (int p = 0; p < options.board_poses; ++p) {
    const Rigid3d& pose = board_poses[p];
    nlohmann::json entry = {
        {"image", StrCat("board_", p < 10 ? "0" : "", p, ".png")},
        {"world_from_board", {{"rotation_wxyz", {pose.rotation.w(), pose.rotation.x(), pose.rotation.y(), pose.rotation.z()}},
                              {"translation_m", {pose.translation.x(), pose.translation.y(), pose.translation.z()}}}}};
    for (int c = 0; c < num_cameras; ++c) {
      entry["corners_in_view"][cameras[c].id] = corners_in_view[static_cast<size_t>(c * options.board_poses + p)];
    }
    poses["poses"].push_back(entry);
  }
  WriteFileAtomically(truth / "board_poses.json", poses.dump(1) + "\n");
  WriteSession(session);
  SessionSynthSummary summary;
  summary.num_frames = static_cast<int>(num_frames);
  summary.num_cameras = num_cameras;
  summary.num_beads = num_beads;
  summary.num_utterances = static_cast<int>(scripts.size());
  summary.duration_s = clock;
  return summary;
}

std::string SimulatedHandLabelsCsv(const Session& session, const std::vector<Trajectory>& projections, int64_t frame,
                                   uint64_t seed) {
  Rng rng(seed);
  std::string csv = "# a virtual user's clicks (facework track --hand-labels)\nframe,camera,bead,u,v\n";
  for (size_t c = 0; c < projections.size(); ++c) {
    const Trajectory& p = projections[c];
    const SessionCamera& camera = session.cameras[c];
    for (size_t b = 0; b < session.beads.size(); ++b) {
      const int k = 3 * static_cast<int>(b);
      if (!(p.value(frame, k + 2) >= 0.95)) continue;
      const Eigen::Vector2d at(p.value(frame, k), p.value(frame, k + 1));
      bool apart = at.x() >= 8 && at.y() >= 8 && at.x() <= camera.width - 9 && at.y() <= camera.height - 9;
      for (size_t o = 0; o < session.beads.size() && apart; ++o) {
        const int m = 3 * static_cast<int>(o);
        const double reach = session.beads[o].colour == session.beads[b].colour ? 8.0 : 6.5;
        apart = o == b || !(p.value(frame, m + 2) > 0) ||
                (Eigen::Vector2d(p.value(frame, m), p.value(frame, m + 1)) - at).norm() >= reach;
      }
      if (!apart) continue;
      const double angle = rng.Uniform(0.0, 2.0 * M_PI);
      csv += StrCat(frame, ",", camera.id, ",", session.beads[b].id, ",", FormatDouble(at.x() + std::cos(angle)), ",",
                    FormatDouble(at.y() + std::sin(angle)), "\n");
    }
  }
  return csv;
}

}  // namespace facework
