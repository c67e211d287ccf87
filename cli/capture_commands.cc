// facework track / triangulate / fill / export: labelled 2-D bead tracks, 3-D
// beads, gap filling and marker files.
#include <algorithm>
#include <cmath>
#include <limits>
#include <filesystem>
#include <map>
#include <memory>
#include <utility>
#include <vector>

#include <nlohmann/json.hpp>

#include "capture/calibration_io.h"
#include "capture/detection_io.h"
#include "capture/gap_filling.h"
#include "capture/hand_labels.h"
#include "capture/marker_io.h"
#include "capture/marker_set.h"
#include "capture/session.h"
#include "capture/session_tracking.h"
#include "capture/track_edits.h"
#include "capture/trc_io.h"
#include "cli/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"
#include "core/quantile.h"
#include "core/strings.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

// The list of hand corrections beside the tracks they were made on.
constexpr const char* kTrackEditsFile = "edits.json";

double Rounded(double x, int digits) {
  const double scale = std::pow(10.0, digits);
  return std::round(x * scale) / scale;
}


}  // namespace

fs::path CalibrationPath(const CommonOptions& options, const Session& session) {
  if (!options.out.empty() && fs::exists(fs::path(options.out) / "calibration.json")) {
    return fs::path(options.out) / "calibration.json";
  }
  if (session.calibration.file) return session.Resolve(*session.calibration.file);
  const fs::path derived = session.DerivedDir() / "calibration.json";
  if (!fs::exists(derived)) {
    throw Error(StrCat(derived.string(), ": no calibration; expected the output of `facework calibrate`"));
  }
  return derived;
}

void RunTrack(const CommonOptions& options, const TrackFlags& flags) {
  const Session session = LoadSession(options.session);
  const Calibration calibration = ReadCalibration(CalibrationPath(options, session));
  TrackSessionOptions track;
  track.threads = options.threads;
  track.roi = flags.roi;
  track.truncate_to_shortest = flags.truncate;
  track.subpixel_phase.enabled = !flags.no_phase_correction;
  if (!flags.hand_labels.empty()) track.hand_labels = ReadHandLabels(flags.hand_labels, session);
  const fs::path folder = OutputDir(options, session) / "tracks";
  // Hand corrections are the user's work: tracking again would lose them.
  const fs::path edits = folder / kTrackEditsFile;
  if (fs::exists(edits) && !flags.discard_edits) {
    throw Error(StrCat(edits.string(), ": the tracks carry hand corrections (`facework fix-tracks`) that tracking "
                                       "again would lose; expected `facework track --discard-edits` to track anyway "
                                       "(the list is kept as edits.discarded.json)"));
  }
  // The unlabelled detections too, for model-based tracking (`facework analyze`).
  std::vector<std::unique_ptr<DetectionWriter>> writers;
  for (const SessionCamera& c : session.cameras) {
    writers.push_back(std::make_unique<DetectionWriter>(folder / (c.id + ".fdet"),
                                                        static_cast<int>(session.palette.size())));
  }
  StepJob step(options);
  const SessionTracks tracks =
      TrackSession(session, calibration, track, step.job(),
                   [&](int64_t f, const std::vector<std::vector<BeadDetection>>& found) {
                     for (size_t c = 0; c < found.size(); ++c) writers[c]->Add(f, found[c]);
                   });
  step.Finish();
  if (tracks.first_labelled_frame < 0) {  // nothing written: the .fdet files are discarded unclosed
    throw Error(StrCat((session.directory / "session.json").string(),
                       ": no frame was labelled: the gluing chart (the beads' \"nominal_m\") registered to the beads "
                       "seen in no frame; expected a chart that fits this face to a few mm, or a frame labelled by "
                       "hand (--hand-labels FILE.csv, docs/formats.md)"));
  }
  // The detections were written raw: their centres get the tracks' phase correction now.
  for (size_t c = 0; c < writers.size(); ++c) {
    writers[c]->Close([&](const BeadDetection& d) { return tracks.CorrectedCentre(static_cast<int>(c), d); });
  }
  WriteSessionTracks(session, tracks, folder);
  if (fs::exists(edits)) fs::rename(edits, folder / "edits.discarded.json");
  int64_t ambiguous = 0;
  for (const TrackingEvent& e : tracks.events) ambiguous += e.kind == TrackingEvent::Kind::kAmbiguous;
  double phase_px = 0;
  int corrected = 0, tables = 0;
  for (const std::vector<SubpixelPhaseEstimate>& camera : tracks.phase_corrections) {
    for (const SubpixelPhaseEstimate& e : camera) {
      phase_px = std::max(phase_px, e.correction.MaxAbsOffsetPx());
      corrected += e.applied;
      ++tables;
    }
  }
  const size_t hand_frames = track.hand_labels ? track.hand_labels->Frames().size() : 0;
  Say(options,
      StrCat("track: ", tracks.labelled_observations, " of ", tracks.detections, " detections labelled, from frame ",
             tracks.first_labelled_frame,
             track.hand_labels ? StrCat(" (started from ", track.hand_labels->labels.size(), " hand labels on ",
                                        hand_frames, hand_frames == 1 ? " frame)" : " frames)")
                               : std::string(" (the gluing chart registered)"),
             "; ", ambiguous, " likely swaps and ", tracks.events.size() - ambiguous,
             " rejected views reported; sub-pixel phase bias removed for ", corrected, " of ", tables,
             " camera colours (up to ", Fixed(phase_px, 3), " px) -> ", folder.string()));
  // Where a user would look first: the beads with the most likely swaps.
  struct Swaps {
    int64_t count = 0, first = 0, last = 0;
  };
  std::map<int, Swaps> by_bead;
  for (const TrackingEvent& e : tracks.events) {
    if (e.kind != TrackingEvent::Kind::kAmbiguous) continue;
    Swaps& s = by_bead[e.bead];
    s.first = s.count == 0 ? e.frame : std::min(s.first, e.frame);
    s.last = s.count == 0 ? e.frame : std::max(s.last, e.frame);
    ++s.count;
  }
  std::vector<std::pair<int64_t, int>> order;  // (-count, bead)
  for (const auto& [bead, s] : by_bead) order.emplace_back(-s.count, bead);
  std::sort(order.begin(), order.end());
  std::vector<std::string> worst;
  for (size_t i = 0; i < std::min<size_t>(3, order.size()); ++i) {
    const Swaps& s = by_bead[order[i].second];
    worst.push_back(
        StrCat(session.beads[order[i].second].id, " (", s.count, " times, frames ", s.first, "-", s.last, ")"));
  }
  if (!worst.empty()) {
    Say(options, StrCat("track: the beads most often reported as likely swaps: ", Join(worst, ", "),
                        "; see events.csv, and correct with `facework fix-tracks` or clicks on a frame "
                        "(--hand-labels)"));
  }
}

struct FixTracksFlags {
  std::vector<std::string> swaps;    // --swap CAM:BEAD_A:BEAD_B:FIRST-LAST
  std::vector<std::string> removes;  // --remove CAM:BEAD:FIRST-LAST
  bool undo = false;                 // --undo: revert the last correction listed
};

// A removal's samples as edits.json keeps them: "first" and per frame u, v, q
// (null for a gap).
nlohmann::json RemovedJson(const SavedSamples& s) {
  nlohmann::json out = {{"first", s.first}};
  for (int k = 0; k < 3; ++k) {
    nlohmann::json column = nlohmann::json::array();
    for (int64_t r = 0; r < s.values.rows(); ++r) {
      if (s.flags(r, k) & kSampleValid) {
        column.push_back(s.values(r, k));
      } else {
        column.push_back(nullptr);
      }
    }
    out[k == 0 ? "u" : k == 1 ? "v" : "q"] = column;
  }
  return out;
}

// edits.json as it stands (its "edits" list checked), or an empty one.
nlohmann::json ReadEditsLog(const fs::path& log_path) {
  nlohmann::json log = {{"format", "facework-track-edits"}, {"format_version", 1}, {"edits", nlohmann::json::array()}};
  if (fs::exists(log_path)) {
    const nlohmann::json old = JsonValue::ParseFile(log_path);
    const JsonValue list = JsonValue(old, log_path.string(), "").Member("edits");
    list.ArraySize();  // an array, or the error names the file and place
    log["edits"] = list.raw();
  }
  return log;
}

// The edit that reverts the last entry of edits.json.
std::unique_ptr<TrackEdit> InverseOf(const JsonValue& entry) {
  const std::string kind = entry.Member("kind").String(), spec = entry.Member("edit").String();
  if (kind == "swap") return ParseSwapSpec(spec);  // a swap undoes itself
  if (kind != "remove") entry.Member("kind").Fail("expected \"swap\" or \"remove\"");
  const std::vector<std::string> parts = Split(spec, ':');
  if (parts.size() != 3) entry.Member("edit").Fail("expected CAM:BEAD:FIRST-LAST");
  const JsonValue removed = entry.Member("removed");
  const int64_t first = removed.Member("first").IntegerInRange(0, std::numeric_limits<int32_t>::max());
  const size_t rows = removed.Member("u").ArraySize();
  Trajectory::Matrix uvq(static_cast<Eigen::Index>(rows), 3);
  for (int k = 0; k < 3; ++k) {
    const JsonValue column = removed.Member(k == 0 ? "u" : k == 1 ? "v" : "q");
    if (column.ArraySize() != rows || rows == 0) column.Fail(StrCat("expected ", rows, " > 0 values, as \"u\""));
    for (size_t r = 0; r < rows; ++r) {
      const JsonValue value = column.Element(r);
      uvq(static_cast<Eigen::Index>(r), k) =
          value.raw().is_null() ? std::numeric_limits<double>::quiet_NaN() : value.Number();
    }
  }
  return std::make_unique<RestoreBeadSamples>(parts[0], parts[1], first, std::move(uvq));
}

// --undo: reverts the last correction of edits.json and drops it from the
// list (the file goes when the list is empty: the tracks are the tracker's).
void UndoLastFix(const CommonOptions& options, const Session& session, const fs::path& folder) {
  const fs::path log_path = folder / kTrackEditsFile;
  nlohmann::json log = ReadEditsLog(log_path);
  const size_t count = log["edits"].size();
  if (count == 0) throw Error(StrCat(log_path.string(), ": no hand corrections to undo"));
  std::unique_ptr<TrackEdit> inverse =
      InverseOf(JsonValue(log, log_path.string(), "").Member("edits").Element(count - 1));
  TrackDocument doc = ReadTrackDocument(session, folder);
  const std::string text = inverse->Text();
  try {
    inverse->Apply(&doc);
  } catch (const Error& e) {
    throw Error(StrCat("fix-tracks --undo: ", e.what(), "; nothing was written"));
  }
  log["edits"].erase(log["edits"].size() - 1);
  WriteTrackDocument(doc, folder);
  if (log["edits"].empty()) {
    fs::remove(log_path);
  } else {
    WriteFileAtomically(log_path, log.dump(2) + "\n");
  }
  Say(options, StrCat("fix-tracks --undo: ", text, " -> ", folder.string(), "; ", log["edits"].size(),
                      " correction(s) left; run `facework triangulate` and the steps after it again"));
}

// Hand corrections of the 2-D labelling (capture/track_edits.h): the swaps,
// then the removals, each checked before anything is written, then the
// tracks and the list of every correction so far (derived/tracks/edits.json:
// format "facework-track-edits", version 1, "edits": [{"kind", "edit"}]).
void RunFixTracks(const CommonOptions& options, const FixTracksFlags& flags) {
  const Session session = LoadSession(options.session);
  const fs::path folder = OutputDir(options, session) / "tracks";
  if (flags.undo) {
    if (!flags.swaps.empty() || !flags.removes.empty()) {
      throw Error("fix-tracks: --undo reverts the last correction alone; expected no --swap or --remove with it");
    }
    UndoLastFix(options, session, folder);
    return;
  }
  if (flags.swaps.empty() && flags.removes.empty()) {
    throw Error("fix-tracks: no correction; expected --swap CAM:BEAD_A:BEAD_B:FIRST-LAST, --remove "
                "CAM:BEAD:FIRST-LAST or --undo");
  }
  std::vector<std::unique_ptr<TrackEdit>> edits;
  for (const std::string& spec : flags.swaps) edits.push_back(ParseSwapSpec(spec));
  for (const std::string& spec : flags.removes) edits.push_back(ParseRemoveSpec(spec));
  TrackDocument doc = ReadTrackDocument(session, folder);
  TrackUndoStack history(&doc);
  std::vector<std::string> done;
  for (std::unique_ptr<TrackEdit>& edit : edits) {
    const std::string kind = edit->Kind(), spec = edit->Spec(), text = edit->Text();
    try {
      history.Push(std::move(edit));
    } catch (const Error& e) {
      throw Error(StrCat("fix-tracks: --", kind, " ", spec, ": ", e.what(), "; nothing was written"));
    }
    done.push_back(text);
  }
  const fs::path log_path = folder / kTrackEditsFile;
  nlohmann::json log = ReadEditsLog(log_path);
  for (const TrackEdit* edit : history.Applied()) {
    nlohmann::json entry = {{"kind", edit->Kind()}, {"edit", edit->Spec()}};
    // What a removal took, so that --undo can put it back.
    if (const auto* remove = dynamic_cast<const RemoveBeadSamples*>(edit)) {
      entry["removed"] = RemovedJson(*remove->removed());
    }
    log["edits"].push_back(entry);
  }
  WriteTrackDocument(doc, folder);
  WriteFileAtomically(log_path, log.dump(2) + "\n");
  Say(options, StrCat("fix-tracks: ", Join(done, "; "), " -> ", folder.string(),
                      "; run `facework triangulate` and the steps after it again"));
}

void RunTriangulate(const CommonOptions& options) {
  const Session session = LoadSession(options.session);
  const Calibration calibration = ReadCalibration(CalibrationPath(options, session));
  const fs::path out = OutputDir(options, session);
  const std::vector<Trajectory> tracks = ReadSessionTracks(session, out / "tracks");
  StepJob step(options);
  const MarkerSet set =
      TriangulateTracks(session, calibration, tracks, TriangulationOptions{}, options.threads, step.job());
  step.Finish();
  WriteMarkerSetBinary(set, out / "beads_3d");
  int64_t valid = 0;
  double sum_cameras = 0.0;
  std::vector<double> reprojection;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      if (!set.IsValid(f, m)) continue;
      ++valid;
      sum_cameras += __builtin_popcount(set.camera_mask(f, m));
      if (std::isfinite(set.reprojection_px(f, m))) reprojection.push_back(set.reprojection_px(f, m));
    }
  }
  Say(options, StrCat("triangulate: ", valid, " of ", set.num_frames() * set.num_markers(), " bead-frames (",
                      Rounded(100.0 * valid / std::max<int64_t>(1, set.num_frames() * set.num_markers()), 1), " %), ",
                      Rounded(sum_cameras / std::max<int64_t>(1, valid), 2), " cameras on average, reprojection RMS ",
                      "median ", Fixed(Quantile(reprojection, 0.5), 3), " px, 95th percentile ",
                      Fixed(Quantile(reprojection, 0.95), 3), " px -> ", (out / "beads_3d.ftraj").string(),
                      " (per bead and frame: beads_3d_quality.ftraj)"));
}

void RunFill(const CommonOptions& options, const FillFlags& flags) {
  const Session session = LoadSession(options.session);
  const fs::path out = OutputDir(options, session);
  MarkerSet set = ReadMarkerSetBinary(out / "beads_3d");
  int64_t gaps_before = 0;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) gaps_before += !set.IsValid(f, m);
  }
  // Pattern fills first (the user named them), then the head's rigid body,
  // then splines for what short gaps remain.
  int64_t pattern = 0;
  for (const std::string& pair : flags.patterns) {
    const size_t colon = pair.find(':');
    const int target = colon == std::string::npos ? -1 : set.FindMarker(pair.substr(0, colon));
    const int donor = colon == std::string::npos ? -1 : set.FindMarker(pair.substr(colon + 1));
    if (target < 0 || donor < 0) {
      throw Error(StrCat("--pattern ", Quote(pair), ": expected TARGET:DONOR, two bead ids of ",
                         (out / "beads_3d.ftraj").string()));
    }
    pattern += FillGapsPattern(target, donor, flags.max_pattern_gap, &set);
  }
  std::vector<int> rigid;
  for (const BeadSpec& b : session.beads) {
    const int m = set.FindMarker(b.id);
    if (b.rigid && m >= 0) rigid.push_back(m);
  }
  RigidFillOptions rigid_options;
  const int64_t by_body = rigid.size() >= 4 ? FillGapsRigid(rigid_options, rigid, &set) : 0;
  SplineFillOptions spline;
  spline.max_gap_frames = flags.max_gap;
  spline.num_threads = options.threads;
  StepJob step(options);
  const int64_t by_spline = FillGapsSpline(spline, &set, {}, step.job());
  step.Finish();
  WriteMarkerSetBinary(set, out / "beads_3d_filled");
  Say(options, StrCat("fill: ", gaps_before, " gaps; filled ", by_spline, " by spline (<= ", flags.max_gap,
                      " frames), ", by_body, " by the head's rigid body, ", pattern, " by pattern -> ",
                      (out / "beads_3d_filled.ftraj").string()));
}

void RunExport(const CommonOptions& options, const ExportFlags& flags) {
  const Session session = LoadSession(options.session);
  const fs::path out = OutputDir(options, session);
  const std::string stem = flags.raw ? "beads_3d" : "beads_3d_filled";
  if (!fs::exists(out / (stem + ".ftraj"))) {
    throw Error(StrCat((out / (stem + ".ftraj")).string(), ": not found; expected the output of `facework ",
                       flags.raw ? "triangulate" : "fill", "`"));
  }
  MarkerSet set = ReadMarkerSetBinary(out / stem);
  for (int m = 0; m < set.num_markers(); ++m) {
    const int b = session.BeadIndex(set.labels[m]);
    if (b >= 0) set.descriptions[m] = session.beads[b].name;
  }
  const fs::path path = out / (flags.name.empty() ? "beads." + flags.format : flags.name);
  int64_t filled = 0;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) filled += set.IsFilled(f, m);
  }
  std::string note;
  if (flags.format == "trc") {
    // TRC cannot mark filled samples (see TrcWriteOptions).
    TrcWriteOptions trc;
    trc.write_filled = flags.trc_filled;
    StepJob step(options);
    WriteTrc(set, path, trc, options.threads, step.job());
    step.Finish();
    if (filled > 0) {
      note = flags.trc_filled ? StrCat("; warning: ", filled,
                                       " gap-filled samples written as plain values (TRC cannot mark them; "
                                       "they read back as measured)")
                              : StrCat("; ", filled,
                                       " gap-filled samples left out as gaps (TRC cannot mark them; --trc-filled "
                                       "writes them, C3D and CSV keep them marked)");
    }
  } else {
    if (flags.trc_filled) throw Error("export: --trc-filled applies to --format trc only");
    StepJob step(options);
    WriteMarkers(set, path, options.threads, step.job());
    step.Finish();
    if (filled > 0) note = StrCat("; ", filled, " gap-filled samples marked as such");
  }
  Say(options,
      StrCat("export: ", set.num_markers(), " beads x ", set.num_frames(), " frames -> ", path.string(), note));
}

// 3-D markers from another system (C3D, TRC or marker CSV) as the session's
// triangulated beads, for the steps after triangulation: each session bead
// takes the file's marker whose label is its id, or else its name.
void RunImport(const CommonOptions& options, const std::string& file) {
  const Session session = LoadSession(options.session);
  const fs::path out = OutputDir(options, session);
  const MarkerSet in = ReadMarkers(file);
  MarkerSet set = MakeMarkerSet(session.BeadIds(), in.positions.time_base(), in.num_frames());
  set.first_frame = in.first_frame;
  std::vector<bool> used(static_cast<size_t>(in.num_markers()), false);
  int matched = 0;
  for (size_t b = 0; b < session.beads.size(); ++b) {
    set.descriptions[b] = session.beads[b].name;
    int m = in.FindMarker(session.beads[b].id);
    if (m < 0) m = in.FindMarker(session.beads[b].name);
    if (m < 0) continue;
    ++matched;
    used[static_cast<size_t>(m)] = true;
    for (int64_t f = 0; f < in.num_frames(); ++f) {
      if (!in.IsValid(f, m)) continue;
      if (in.IsFilled(f, m)) {
        set.SetFilled(f, static_cast<int>(b), in.Position(f, m));
      } else {
        set.SetMeasured(f, static_cast<int>(b), in.Position(f, m), in.residual_m(f, m), in.camera_mask(f, m),
                        in.reprojection_px(f, m));
      }
    }
  }
  std::vector<std::string> unknown;
  for (int m = 0; m < in.num_markers(); ++m) {
    if (!used[static_cast<size_t>(m)]) unknown.push_back(Quote(in.labels[static_cast<size_t>(m)]));
  }
  if (matched == 0) {
    throw Error(StrCat(file, ": none of its ", in.num_markers(), " labels is a bead id or name of ",
                       (session.directory / "session.json").string(), " (its first: ",
                       in.num_markers() > 0 ? in.labels[0] : std::string("none"), "; expected e.g. ",
                       session.beads.empty() ? std::string("?") : session.beads[0].id, ")"));
  }
  CreateFolders(out);
  WriteMarkerSetBinary(set, out / "beads_3d");
  std::string note;
  if (!unknown.empty()) {
    note = StrCat("; ", unknown.size(), " marker(s) not in the session left out: ",
                  Join(std::vector<std::string>(unknown.begin(), unknown.begin() + std::min<size_t>(unknown.size(), 5)),
                       ", "),
                  unknown.size() > 5 ? ", ..." : "");
  }
  const double rate = in.positions.time_base().rate_hz();
  if (!session.cameras.empty() && std::abs(rate - session.cameras[0].fps) > 1e-6 * rate) {
    note += StrCat("; warning: the file is at ", Fixed(rate, 3), " Hz, the session's cameras at ",
                   Fixed(session.cameras[0].fps, 3), " Hz");
  }
  Say(options, StrCat("import: ", matched, " of ", session.beads.size(), " beads x ", in.num_frames(), " frames from ",
                      file, note, " -> ", (out / "beads_3d.ftraj").string()));
}

CLI::App* ExportCommand(CLI::App* app) {
  for (CLI::App* sub : app->get_subcommands({})) {
    if (sub->get_name() == "export") return sub;
  }
  CLI::App* exporter = app->add_subcommand(
      "export",
      "Export derived data: by itself the 3-D beads as C3D or CSV (filled samples stay marked) or TRC (filled "
      "samples left out unless --trc-filled); "
      "`export units` the unit inventory for concatenative synthesis");
  exporter->require_subcommand(0, 1);
  return exporter;
}

void AddCaptureCommands(CLI::App* app) {
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<TrackFlags>();
    CLI::App* track = app->add_subcommand(
        "track", "Detect the beads in every frame of every camera and label them over time (2-D tracks)");
    AddCommonOptions(track, options.get(), true);
    track->add_flag("--roi", flags->roi, "Detect in windows around the predicted beads (faster)");
    track->add_flag("--truncate-to-shortest", flags->truncate,
                    "Cameras of different lengths: track only the frames they all have");
    track->add_flag("--no-phase-correction", flags->no_phase_correction,
                    "Keep the bead centres' sub-pixel phase bias (derived/tracks/subpixel_phase.json)");
    track->add_flag("--discard-edits", flags->discard_edits,
                    "Track again over tracks corrected by hand (fix-tracks); their list becomes edits.discarded.json");
    track->add_option("--hand-labels", flags->hand_labels,
                      "Start the labelling from frames labelled by hand (CSV: frame,camera,bead,u,v; each labelled "
                      "frame corrects the tracking) instead of the gluing chart's registration");
    track->callback([options, flags]() { RunTrack(*options, *flags); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<FixTracksFlags>();
    CLI::App* fix = app->add_subcommand(
        "fix-tracks", "Correct the 2-D labelling by hand: swap two beads' labels or remove one over frames");
    AddCommonOptions(fix, options.get(), true);
    fix->add_option("--swap", flags->swaps, "CAM:BEAD_A:BEAD_B:FIRST-LAST (frames, inclusive); repeatable");
    fix->add_option("--remove", flags->removes, "CAM:BEAD:FIRST-LAST, applied after the swaps; repeatable");
    fix->add_flag("--undo", flags->undo, "Revert the last correction listed in derived/tracks/edits.json");
    fix->callback([options, flags]() { RunFixTracks(*options, *flags); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    CLI::App* triangulate = app->add_subcommand(
        "triangulate", "3-D beads from the 2-D tracks: DLT, Gauss-Newton refinement, view selection");
    AddCommonOptions(triangulate, options.get(), true);
    triangulate->callback([options]() { RunTriangulate(*options); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<FillFlags>();
    CLI::App* fill = app->add_subcommand(
        "fill", "Fill gaps in the 3-D beads: pattern (named donors), rigid body (head beads), spline (short gaps)");
    AddCommonOptions(fill, options.get(), true);
    fill->add_option("--max-gap", flags->max_gap, "Longest gap filled by spline [frames]")
        ->capture_default_str()
        ->check(CLI::Range(1, 100000));
    fill->add_option("--pattern", flags->patterns, "TARGET:DONOR: fill TARGET's gaps from DONOR's motion");
    fill->add_option("--max-pattern-gap", flags->max_pattern_gap, "Longest gap filled by pattern [frames]")
        ->capture_default_str()
        ->check(CLI::Range(1, 1000000));
    fill->callback([options, flags]() { RunFill(*options, *flags); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    auto file = std::make_shared<std::string>();
    CLI::App* importer = app->add_subcommand(
        "import",
        "3-D markers from another system (C3D, TRC or CSV) as the session's triangulated beads "
        "(derived/beads_3d.ftraj), labelled by bead id or name, for fill, fit and pca (analyze also needs the "
        "2-D tracks)");
    AddCommonOptions(importer, options.get(), true);
    importer->add_option("FILE", *file, "Marker file: .c3d, .trc or .csv")->required();
    importer->callback([options, file]() { RunImport(*options, *file); });
  }
  {
    auto options = std::make_shared<CommonOptions>();
    auto flags = std::make_shared<ExportFlags>();
    CLI::App* exporter = ExportCommand(app);
    AddCommonOptions(exporter, options.get(), true);
    // --session is required for `export` alone, not for `export units`.
    CLI::Option* session = exporter->get_option("--session");
    session->required(false);
    exporter->parse_complete_callback([exporter, session]() {
      if (exporter->get_subcommands().empty() && session->count() == 0) throw CLI::RequiredError("--session");
    });
    exporter->add_option("--format", flags->format, "c3d, trc or csv")
        ->capture_default_str()
        ->check(CLI::IsMember({"c3d", "trc", "csv"}));
    exporter->add_option("--name", flags->name, "File name in the output folder (default beads.<format>)");
    exporter->add_flag("--raw", flags->raw, "Export the triangulated beads before gap filling");
    exporter->add_flag("--trc-filled", flags->trc_filled,
                       "TRC only: write the gap-filled samples as plain values (TRC cannot mark them, so by default "
                       "they are left out as gaps)");
    exporter->callback([exporter, options, flags]() {
      if (exporter->get_subcommands().empty()) RunExport(*options, *flags);
    });
  }
}

}  // namespace facework
