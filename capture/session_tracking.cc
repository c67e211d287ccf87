#include "capture/session_tracking.h"

#include <stdlib.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <sstream>
#include <system_error>

#include <nlohmann/json.hpp>

#include "capture/media_reader.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"
#include "core/trajectory_io.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

std::string SessionFile(const Session& session) { return (session.directory / "session.json").string(); }

std::vector<TrackedBeadSpec> TrackedBeads(const Session& session) {
  std::vector<TrackedBeadSpec> beads;
  for (size_t b = 0; b < session.beads.size(); ++b) {
    const BeadSpec& spec = session.beads[b];
    if (!spec.nominal_m) {
      throw Error(StrCat(SessionFile(session), ": /beads/", b, " (", spec.id,
                         "): tracking needs \"nominal_m\" for every bead (the gluing chart that labels them)"));
    }
    TrackedBeadSpec t;
    t.colour = session.PaletteIndex(spec.colour);
    t.rigid = spec.rigid;
    t.chart_m = Eigen::Vector3d((*spec.nominal_m)[0], (*spec.nominal_m)[1], (*spec.nominal_m)[2]);
    beads.push_back(t);
  }
  return beads;
}

int64_t CommonFrameCount(const Session& session, const std::vector<std::unique_ptr<FrameReader>>& readers,
                         bool truncate) {
  int64_t shortest = readers[0]->num_frames(), longest = shortest;
  for (const auto& r : readers) {
    shortest = std::min(shortest, r->num_frames());
    longest = std::max(longest, r->num_frames());
  }
  if (shortest != longest && !truncate) {
    std::vector<std::string> counts;
    for (size_t c = 0; c < readers.size(); ++c) {
      counts.push_back(StrCat(session.cameras[c].id, ": ", readers[c]->num_frames()));
    }
    throw Error(StrCat(SessionFile(session), ": cameras have different frame counts (", Join(counts, ", "),
                       "); expected synchronised footage of equal length, or choose to track only the common "
                       "frames (--truncate-to-shortest)"));
  }
  const SessionCamera& first = session.cameras[0];
  for (const SessionCamera& c : session.cameras) {
    if (c.fps != first.fps || std::abs(c.time_offset_s - first.time_offset_s) > 0.5 / first.fps) {
      throw Error(StrCat(SessionFile(session), ": camera ", c.id, " runs at ", c.fps, " fps from ", c.time_offset_s,
                         " s but ", first.id, " at ", first.fps, " fps from ", first.time_offset_s,
                         " s; tracking expects hardware-synchronised cameras (same rate and clock)"));
    }
  }
  return shortest;
}

// Every camera's detections of frames 0, 1, 2, ... kept for the backward
// pass of labelling from hand labels, in an unlinked temporary file (about
// 30 kB a frame with 4 cameras: a long session labelled near its end would
// otherwise hold them all in memory). Read back exactly as written.
class KeptDetections {
 public:
  KeptDetections() = default;
  KeptDetections(const KeptDetections&) = delete;
  KeptDetections& operator=(const KeptDetections&) = delete;
  ~KeptDetections() {
    if (file_ != nullptr) std::fclose(file_);
  }

  void Add(const std::vector<std::vector<BeadDetection>>& frame) {
    if (file_ == nullptr) Open();
    offsets_.push_back(end_);
    for (const std::vector<BeadDetection>& camera : frame) {
      const uint32_t count = static_cast<uint32_t>(camera.size());
      Write(&count, sizeof(count));
      records_.resize(count);
      for (uint32_t i = 0; i < count; ++i) {
        const BeadDetection& d = camera[i];
        records_[i] = {d.centre_px.x(), d.centre_px.y(), d.area_px, d.roundness, d.confidence, d.colour};
      }
      if (count > 0) Write(records_.data(), count * sizeof(Record));
    }
    num_cameras_ = static_cast<int>(frame.size());
  }
  int64_t size() const { return static_cast<int64_t>(offsets_.size()); }
  std::vector<std::vector<BeadDetection>> Read(int64_t frame) const {
    FACEWORK_CHECK(frame >= 0 && frame < size());
    read_since_write_ = true;
    if (std::fseek(file_, static_cast<long>(offsets_[frame]), SEEK_SET) != 0) Fail();
    std::vector<std::vector<BeadDetection>> out(num_cameras_);
    for (std::vector<BeadDetection>& camera : out) {
      uint32_t count = 0;
      if (std::fread(&count, sizeof(count), 1, file_) != 1) Fail();
      records_.resize(count);
      if (count > 0 && std::fread(records_.data(), sizeof(Record), count, file_) != count) Fail();
      camera.resize(count);
      for (uint32_t i = 0; i < count; ++i) {
        const Record& r = records_[i];
        camera[i].centre_px = Eigen::Vector2d(r.u, r.v);
        camera[i].area_px = r.area, camera[i].roundness = r.roundness, camera[i].confidence = r.confidence;
        camera[i].colour = r.colour;
      }
    }
    return out;
  }

 private:
  struct Record {  // a BeadDetection's fields, exactly
    double u, v, area, roundness, confidence;
    int32_t colour;
  };
  static_assert(sizeof(BeadDetection) == 2 * sizeof(double) + 8 + 3 * sizeof(double),
                "a field added to BeadDetection must be added to Record too");
  // Appends. A stream that was read must seek before it writes again; one
  // that only wrote must not, since a seek flushes its buffer.
  void Write(const void* data, size_t bytes) {
    if (read_since_write_ && std::fseek(file_, static_cast<long>(end_), SEEK_SET) != 0) Fail();
    read_since_write_ = false;
    if (std::fwrite(data, 1, bytes, file_) != bytes) Fail();
    end_ += bytes;
  }
  // A file in the temporary folder (TMPDIR, else /tmp), unlinked at once:
  // it goes when it is closed, also when tracking fails or is cancelled.
  void Open() {
    std::error_code error;
    const fs::path folder = fs::temp_directory_path(error);
    if (error) {
      throw Error(StrCat("tracking: no temporary folder for the detections the backward labelling reads (",
                         error.message(), "); expected TMPDIR, if set, to name a writable folder"));
    }
    std::string name = (folder / "facework_detections_XXXXXX").string();
    const int fd = ::mkstemp(name.data());
    if (fd < 0 || (::unlink(name.c_str()), (file_ = ::fdopen(fd, "w+b")) == nullptr)) {
      const std::string reason = std::strerror(errno);
      if (fd >= 0) ::close(fd);
      throw Error(StrCat("tracking: cannot create ", name, " for the detections the backward labelling reads (",
                         reason, "); expected a writable temporary folder (TMPDIR)"));
    }
  }
  [[noreturn]] static void Fail() {
    throw Error(StrCat("tracking: the temporary file of detections for the backward labelling failed (",
                       std::strerror(errno), "); expected room in the temporary folder (TMPDIR)"));
  }
  std::FILE* file_ = nullptr;
  mutable std::vector<Record> records_;  // scratch
  mutable bool read_since_write_ = false;
  uint64_t end_ = 0;
  std::vector<uint64_t> offsets_;
  int num_cameras_ = 0;
};

// The backward pass that labelling from frames labelled by hand adds to the
// forward one, and how the two are merged. The labelled frames are F0 < ...
// < Fn (`frames`); the forward pass started at F0 and was corrected at each
// later Fk (Track's `given`). The backward pass mirrors it: it starts at Fn
// from the forward labels there and runs down to frame 0, corrected at each
// earlier Fk. In frame f a bead takes the labels of the pass anchored nearer
// on a hand label of that bead: the forward one where the bead was labelled
// by hand in a frame at or before f no farther than the next frame that
// labels it (or where no frame labels it at all), the backward one
// otherwise, and always before F0. A detection two beads would then share
// is a gap in both. `forwards[f - F0]` are the forward labels of frames
// F0..Fn and `kept` holds the detections of frames 0..Fn; the forward pass's
// events in `events` are swapped for the backward pass's where those labels
// are used. `store` receives every frame 0..Fn once.
void MergeBackwardPass(const std::vector<Camera>& cameras, const std::vector<TrackedBeadSpec>& beads,
                       const BeadTrackerOptions& options, const std::string& source,
                       const std::vector<int64_t>& frames, const KeptDetections& kept,
                       const std::vector<FrameLabels>& forwards,
                       const std::map<int64_t, std::vector<std::vector<int>>>& given, JobControl& job,
                       std::vector<TrackingEvent>* events,
                       const std::function<void(int64_t, const std::vector<std::vector<BeadDetection>>&,
                                                const FrameLabels&)>& store) {
  const int num_cameras = static_cast<int>(cameras.size());
  const int num_beads = static_cast<int>(beads.size());
  const int64_t first = frames.front(), last = frames.back();
  // labelled_at[b]: the frames that label bead b by hand (in some camera).
  std::vector<std::vector<int64_t>> labelled_at(num_beads);
  for (const int64_t f : frames) {
    for (int b = 0; b < num_beads; ++b) {
      bool here = false;
      for (const std::vector<int>& camera : given.at(f)) here |= camera[b] >= 0;
      if (here) labelled_at[b].push_back(f);
    }
  }
  const auto forwards_wins = [&](int64_t f, int b) {
    if (f < first) return false;
    const std::vector<int64_t>& at = labelled_at[b];
    const auto next = std::upper_bound(at.begin(), at.end(), f);
    if (next == at.end()) return true;
    return next != at.begin() && f - *(next - 1) <= *next - f;
  };
  std::vector<TrackingEvent> merged;
  for (const TrackingEvent& e : *events) {
    if (forwards_wins(e.frame, e.bead)) merged.push_back(e);
  }
  const std::vector<std::vector<BeadDetection>> at_last = kept.Read(last);
  store(last, at_last, forwards[last - first]);
  if (last == 0) {
    *events = std::move(merged);
    return;
  }
  BeadTracker backwards(cameras, beads, options);
  try {
    backwards.TrackFromLabels(last, at_last, forwards[last - first].labels);
  } catch (const Error& e) {
    throw Error(StrCat(source, ": the backward labelling from frame ", last,
                       " (the last labelled by hand) starts from the labels tracked there, but ", e.what()));
  }
  for (int64_t f = last - 1; f >= 0; --f) {
    job.ThrowIfCancelled();
    const auto by_hand = given.find(f);
    const std::vector<std::vector<BeadDetection>> found = kept.Read(f);
    FrameLabels labels = backwards.Track(f, found, by_hand != given.end() ? &by_hand->second : nullptr);
    if (f >= first) {
      const FrameLabels& forward = forwards[f - first];
      std::vector<char> forwards_here(num_beads);
      for (int b = 0; b < num_beads; ++b) forwards_here[b] = forwards_wins(f, b);
      for (int c = 0; c < num_cameras; ++c) {
        std::vector<int>& camera = labels.labels[c];
        for (int b = 0; b < num_beads; ++b) {
          if (forwards_here[b]) camera[b] = forward.labels[c][b];
        }
        std::vector<int> claims(found[c].size(), 0);
        for (const int d : camera) {
          if (d >= 0) ++claims[d];
        }
        for (int& d : camera) {
          if (d >= 0 && claims[d] > 1) d = -1;
        }
      }
      labels.labelled = true;
    }
    store(f, found, labels);
  }
  for (const TrackingEvent& e : backwards.events()) {
    if (e.frame < last && !forwards_wins(e.frame, e.bead)) merged.push_back(e);
  }
  std::stable_sort(merged.begin(), merged.end(),
                   [](const TrackingEvent& a, const TrackingEvent& b) { return a.frame < b.frame; });
  *events = std::move(merged);
}

const char* KindName(TrackingEvent::Kind kind) {
  return kind == TrackingEvent::Kind::kAmbiguous ? "ambiguous" : "rejected_view";
}

}  // namespace

void TrackSessionOptions::Check() const {
  detector.Check();
  tracker.Check();
  if (colour_learning_frames < 1) throw Error("tracking: colour_learning_frames must be >= 1");
  if (batch_frames < 1) throw Error("tracking: batch_frames must be >= 1");
  if (roi_refresh_frames < 1) throw Error("tracking: roi_refresh_frames must be >= 1");
  if (!(hand_label_snap_px > 0)) throw Error("tracking: hand_label_snap_px must be > 0");
  roi_windows.Check();
  subpixel_phase.Check();
}

std::vector<std::string> TrackChannelNames(const std::vector<std::string>& bead_ids) {
  std::vector<std::string> names;
  for (const std::string& id : bead_ids) {
    for (const char* axis : {".u", ".v", ".q"}) names.push_back(id + axis);
  }
  return names;
}

std::vector<Camera> SessionCameras(const Session& session, const Calibration& calibration,
                                   const std::string& calibration_name) {
  std::vector<Camera> cameras;
  for (const SessionCamera& c : session.cameras) {
    const CameraCalibration* found = calibration.Find(c.id);
    if (!found) {
      throw Error(StrCat(calibration_name, ": no camera \"", c.id, "\"; expected every camera of ",
                         SessionFile(session), " (run `facework calibrate`)"));
    }
    cameras.push_back(found->camera);
  }
  return cameras;
}

SessionTracks TrackSession(const Session& session, const Calibration& calibration, const TrackSessionOptions& options,
                           JobControl& job, const DetectionObserver& on_detections) {
  options.Check();
  const std::vector<Camera> cameras = SessionCameras(session, calibration, "calibration");
  const std::vector<TrackedBeadSpec> beads = TrackedBeads(session);
  const int num_cameras = static_cast<int>(session.cameras.size());
  std::vector<std::unique_ptr<FrameReader>> readers;
  for (const SessionCamera& c : session.cameras) {
    readers.push_back(std::make_unique<FrameReader>(session, c.footage, StrCat("camera ", c.id), c.width, c.height));
  }
  const int64_t num_frames = CommonFrameCount(session, readers, options.truncate_to_shortest);
  const std::vector<int64_t> hand_frames = options.hand_labels ? options.hand_labels->Frames() : std::vector<int64_t>();
  if (options.hand_labels) {
    for (const HandLabel& label : options.hand_labels->labels) {
      if (label.frame < num_frames) continue;
      throw Error(StrCat(options.hand_labels->source, ":", label.line, ": a label of frame ", label.frame,
                         ", but the footage has ", num_frames, " frames (0 to ", num_frames - 1, ")"));
    }
  }

  // Each camera's colour model from its first frames (a reader of its own,
  // since videos read forwards only).
  std::vector<BeadDetector> detectors;
  for (int c = 0; c < num_cameras; ++c) {
    FrameReader learner(session, session.cameras[c].footage, StrCat("camera ", session.cameras[c].id),
                        session.cameras[c].width, session.cameras[c].height);
    std::vector<cv::Mat> frames;
    for (int64_t f = 0; f < std::min<int64_t>(options.colour_learning_frames, num_frames); ++f) {
      frames.push_back(learner.Read(f));
    }
    BeadColourModel model = BeadColourModel::FromPalette(session.palette);
    model.Learn(frames, options.detector.min_chroma);
    detectors.emplace_back(model, options.detector);
  }

  SessionTracks out;
  const std::vector<std::string> ids = session.BeadIds();
  for (const SessionCamera& c : session.cameras) {
    out.camera_ids.push_back(c.id);
    out.tracks.emplace_back(TimeBase(c.fps, c.time_offset_s), TrackChannelNames(ids), num_frames);
  }
  BeadTracker tracker(cameras, beads, options.tracker);
  const int threads = ResolveNumThreads(options.threads);
  // The labelled centres' phases per camera, palette colour (beads of
  // different colours mix with the skin differently under chroma
  // subsampling) and half of the beads (even and odd index), whose
  // corrections must agree.
  const int num_colours = static_cast<int>(session.palette.size());
  const std::vector<SubpixelPhaseHistogram> camera_phases(2 * num_colours,
                                                          SubpixelPhaseHistogram(options.subpixel_phase));
  std::vector<std::vector<SubpixelPhaseHistogram>> phases(num_cameras, camera_phases);
  // One frame's labels into the tracks and the phase histograms.
  const auto store = [&](int64_t f, const std::vector<std::vector<BeadDetection>>& found, const FrameLabels& labels) {
    if (labels.labelled && (out.first_labelled_frame < 0 || f < out.first_labelled_frame)) {
      out.first_labelled_frame = f;
    }
    for (int c = 0; c < num_cameras; ++c) {
      for (size_t b = 0; b < beads.size(); ++b) {
        const int d = labels.labels[c][b];
        if (d < 0) continue;
        ++out.labelled_observations;
        phases[c][2 * beads[b].colour + b % 2].Add(found[c][d].centre_px);
        out.tracks[c].Set(f, 3 * static_cast<int>(b), found[c][d].centre_px.x());
        out.tracks[c].Set(f, 3 * static_cast<int>(b) + 1, found[c][d].centre_px.y());
        out.tracks[c].Set(f, 3 * static_cast<int>(b) + 2, found[c][d].confidence);
      }
    }
  };
  // Labels given by hand: forwards from their first frame as it comes, the
  // later labelled frames correcting it (Track's `given`); then backwards
  // from the last labelled frame to frame 0 by a second tracker over the
  // detections kept until then (MergeBackwardPass).
  const HandLabels* hand = options.hand_labels ? &*options.hand_labels : nullptr;
  KeptDetections kept;                                     // frames [0, last labelled]
  std::vector<FrameLabels> forwards_kept;                  // forward labels of [first, last labelled], no points
  std::map<int64_t, std::vector<std::vector<int>>> given;  // labelled frame -> its labels, as detection indices
  const auto snap = [&](int64_t f,
                        const std::vector<std::vector<BeadDetection>>& found) -> const std::vector<std::vector<int>>& {
    return given.emplace(f, SnapHandLabels(*hand, f, session, found, options.hand_label_snap_px)).first->second;
  };
  const auto start_from_hand = [&](BeadTracker* t, int64_t f, const std::vector<std::vector<BeadDetection>>& found,
                                   const std::vector<std::vector<int>>& labels) {
    try {
      return t->TrackFromLabels(f, found, labels);
    } catch (const Error& e) {
      throw Error(StrCat(hand->source, ": ", e.what()));
    }
  };
  const auto record = [&](int64_t f, const std::vector<std::vector<BeadDetection>>& found) {
    if (on_detections) on_detections(f, found);
    for (int c = 0; c < num_cameras; ++c) out.detections += static_cast<int64_t>(found[c].size());
    if (!hand) {
      store(f, found, tracker.Track(f, found));
    } else if (f < hand_frames.front()) {
      kept.Add(found);
    } else {
      const bool labelled_here = std::binary_search(hand_frames.begin(), hand_frames.end(), f);
      const std::vector<std::vector<int>>* here = labelled_here ? &snap(f, found) : nullptr;
      FrameLabels labels = f == hand_frames.front() ? start_from_hand(&tracker, f, found, *here)
                                                    : tracker.Track(f, found, here);
      if (f <= hand_frames.back()) {
        kept.Add(found);
        labels.points.clear();  // only the labels are merged
        forwards_kept.push_back(std::move(labels));
      } else {
        store(f, found, labels);
      }
    }
    job.Advance(num_cameras);
  };

  job.Begin("tracking the beads", num_frames * num_cameras);
  if (!options.roi) {
    const int64_t batch = options.batch_frames;
    std::vector<std::vector<cv::Mat>> images(num_cameras, std::vector<cv::Mat>(batch));
    for (int64_t first = 0; first < num_frames; first += batch) {
      job.ThrowIfCancelled();
      const int64_t count = std::min(batch, num_frames - first);
      ParallelFor(0, num_cameras, threads, [&](int64_t c) {
        for (int64_t f = first; f < first + count; ++f) readers[c]->Read(f, &images[c][f - first]);
      });
      std::vector<std::vector<std::vector<BeadDetection>>> found(count,
                                                                 std::vector<std::vector<BeadDetection>>(num_cameras));
      ParallelFor(0, count * num_cameras, threads, [&](int64_t k) {
        const int64_t i = k / num_cameras;
        const int c = static_cast<int>(k % num_cameras);
        found[i][c] = detectors[c].Detect(images[c][i]);
      });
      for (int64_t i = 0; i < count; ++i) record(first + i, found[i]);
    }
  } else {
    for (int64_t f = 0; f < num_frames; ++f) {
      job.ThrowIfCancelled();
      // The frames up to the last labelled by hand are detected whole: for
      // the clicks to find their beads, and for the backward pass, which
      // may look for beads where the forward one would not.
      const bool full = !tracker.labelled() || f % options.roi_refresh_frames == 0 ||
                        (!hand_frames.empty() && f <= hand_frames.back());
      const std::vector<std::vector<cv::Rect>> rois = tracker.PredictRois(options.roi_windows);
      std::vector<std::vector<BeadDetection>> found(num_cameras);
      ParallelFor(0, num_cameras, threads, [&](int64_t c) {
        const cv::Mat image = readers[c]->Read(f);
        found[c] = full ? detectors[c].Detect(image) : detectors[c].DetectInRois(image, rois[c]);
      });
      record(f, found);
    }
  }
  out.events = tracker.events();
  if (hand) {
    job.ThrowIfCancelled();
    MergeBackwardPass(cameras, beads, options.tracker, hand->source, hand_frames, kept, forwards_kept, given, job,
                      &out.events, store);
  }
  // The phase bias shows only over many frames, so it is removed once they
  // are all tracked (labelling does not need a tenth of a pixel).
  for (int c = 0; c < num_cameras; ++c) {
    const std::vector<SubpixelPhaseEstimate>& estimates =
        out.phase_corrections.emplace_back(EstimateSubpixelPhasePerColour(phases[c]));
    Trajectory& track = out.tracks[c];
    for (int64_t f = 0; f < num_frames; ++f) {
      for (size_t b = 0; b < beads.size(); ++b) {
        const int u = 3 * static_cast<int>(b);
        if (!track.IsValid(f, u)) continue;
        const Eigen::Vector2d p =
            estimates[beads[b].colour].correction.Apply(Eigen::Vector2d(track.value(f, u), track.value(f, u + 1)));
        track.Set(f, u, p.x());
        track.Set(f, u + 1, p.y());
      }
    }
  }
  return out;
}

Eigen::Vector2d SessionTracks::CorrectedCentre(int camera, const BeadDetection& d) const {
  FACEWORK_CHECK(camera >= 0 && camera < static_cast<int>(phase_corrections.size()));
  FACEWORK_CHECK(d.colour >= 0 && d.colour < static_cast<int>(phase_corrections[camera].size()));
  return phase_corrections[camera][d.colour].correction.Apply(d.centre_px);
}

void WriteSessionTracks(const Session& session, const SessionTracks& tracks, const fs::path& folder) {
  CreateFolders(folder);
  for (size_t c = 0; c < tracks.tracks.size(); ++c) {
    WriteTrajectoryBinary(tracks.tracks[c], folder / (tracks.camera_ids[c] + ".ftraj"), ValuePrecision::kFloat32);
  }
  std::ostringstream csv;
  csv << "kind,frame,camera,bead,rival\n";
  for (const TrackingEvent& e : tracks.events) {
    csv << KindName(e.kind) << ',' << e.frame << ',' << tracks.camera_ids[e.camera] << ',' << session.beads[e.bead].id
        << ',' << (e.other_bead >= 0 ? session.beads[e.other_bead].id : "") << '\n';
  }
  WriteFileAtomically(folder / "events.csv", csv.str());
  nlohmann::json phase = {{"format", "facework-subpixel-phase"}, {"format_version", 1}};
  phase["cameras"] = nlohmann::json::object();
  for (size_t c = 0; c < tracks.phase_corrections.size(); ++c) {
    nlohmann::json& camera = phase["cameras"][tracks.camera_ids[c]];
    camera = nlohmann::json::object();
    for (size_t k = 0; k < tracks.phase_corrections[c].size(); ++k) {
      const SubpixelPhaseEstimate& e = tracks.phase_corrections[c][k];
      phase["period_px"] = e.correction.period_px();
      camera[session.palette[k].name] = {{"samples", e.samples},
                                         {"signal_px", e.signal_px},
                                         {"noise_px", e.noise_px},
                                         {"applied", e.applied},
                                         {"from", e.source},
                                         {"x_offsets_px", e.correction.offsets_px()[0]},
                                         {"y_offsets_px", e.correction.offsets_px()[1]}};
    }
  }
  WriteFileAtomically(folder / "subpixel_phase.json", phase.dump(2) + "\n");
}

std::vector<Trajectory> ReadSessionTracks(const Session& session, const fs::path& folder) {
  std::vector<Trajectory> tracks;
  for (const SessionCamera& c : session.cameras) {
    const fs::path path = folder / (c.id + ".ftraj");
    if (!fs::exists(path)) {
      throw Error(StrCat(path.string(), ": no 2-D tracks for camera ", c.id, " (run `facework track`)"));
    }
    Trajectory t = ReadTrajectoryBinary(path);
    for (const BeadSpec& b : session.beads) {
      if (!t.FindChannel(b.id + ".u") || !t.FindChannel(b.id + ".v")) {
        throw Error(StrCat(path.string(), ": no channels ", b.id, ".u/.v; expected tracks of every bead of ",
                           SessionFile(session)));
      }
    }
    tracks.push_back(std::move(t));
  }
  return tracks;
}

BeadDetectorOptions TrackingDetectorOptions() {
  BeadDetectorOptions options;
  options.fit_touching = true;
  return options;
}

MarkerSet TriangulateTracks(const Session& session, const Calibration& calibration,
                            const std::vector<Trajectory>& tracks, const TriangulationOptions& options, int threads,
                            JobControl& job) {
  options.Check();
  const std::vector<Camera> cameras = SessionCameras(session, calibration, "calibration");
  FACEWORK_CHECK_EQ(tracks.size(), cameras.size());
  int64_t num_frames = tracks[0].num_frames();
  for (const Trajectory& t : tracks) num_frames = std::min(num_frames, t.num_frames());
  MarkerSet set = MakeMarkerSet(session.BeadIds(), tracks[0].time_base(), num_frames);
  for (size_t b = 0; b < session.beads.size(); ++b) set.descriptions[b] = session.beads[b].name;
  // Channel indices per camera and bead; the confidence's is -1 when the
  // tracks have none (every view then counts as confident).
  std::vector<std::vector<std::array<int, 3>>> channel(tracks.size());
  for (size_t c = 0; c < tracks.size(); ++c) {
    for (const BeadSpec& b : session.beads) {
      const std::optional<int> q = tracks[c].FindChannel(b.id + ".q");
      channel[c].push_back({tracks[c].ChannelIndex(b.id + ".u"), tracks[c].ChannelIndex(b.id + ".v"), q ? *q : -1});
    }
  }
  job.Begin("triangulating", num_frames);
  ParallelFor(0, num_frames, ResolveNumThreads(threads), [&](int64_t f) {
    job.ThrowIfCancelled();
    for (size_t b = 0; b < session.beads.size(); ++b) {
      std::vector<PointObservation> views;
      for (size_t c = 0; c < tracks.size(); ++c) {
        const auto [u, v, q] = channel[c][b];
        if (tracks[c].IsValid(f, u) && tracks[c].IsValid(f, v)) {
          const double confidence = q >= 0 && tracks[c].IsValid(f, q) ? tracks[c].value(f, q) : 1.0;
          views.push_back(
              {static_cast<int>(c), Eigen::Vector2d(tracks[c].value(f, u), tracks[c].value(f, v)), confidence});
        }
      }
      const std::optional<TriangulatedPoint> p = TriangulatePoint(cameras, views, options);
      if (p) {
        set.SetMeasured(f, static_cast<int>(b), p->position_m, p->ray_residual_m, p->inlier_mask,
                        p->reprojection_rms_px);
      }
    }
    job.Advance();
  });
  return set;
}

}  // namespace facework
