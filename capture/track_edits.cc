#include "capture/track_edits.h"

#include <charconv>
#include <cmath>
#include <utility>

#include "capture/session_tracking.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

int IndexOf(const std::vector<std::string>& ids, const std::string& id, const char* what) {
  for (size_t i = 0; i < ids.size(); ++i) {
    if (ids[i] == id) return static_cast<int>(i);
  }
  throw Error(StrCat("no ", what, " ", Quote(id), " in the tracks; expected one of ", Join(ids, ", ")));
}

// The channels u, v, q of a bead.
std::vector<int> BeadChannels(int bead) { return {3 * bead, 3 * bead + 1, 3 * bead + 2}; }

void CheckRange(const TrackDocument& doc, int camera, FrameRange frames) {
  const int64_t n = doc.tracks[static_cast<size_t>(camera)].num_frames();
  if (frames.first < 0 || frames.last < frames.first || frames.last >= n) {
    throw Error(StrCat("frames ", frames.first, "-", frames.last, " of camera ", doc.camera_ids[camera],
                       "; expected a range within 0-", n - 1));
  }
}

SavedSamples Save(const TrackDocument& doc, int camera, FrameRange frames, std::vector<int> channels) {
  const Trajectory& t = doc.tracks[static_cast<size_t>(camera)];
  SavedSamples s;
  s.camera = camera;
  s.first = frames.first;
  s.channels = std::move(channels);
  const int64_t rows = frames.last - frames.first + 1;
  s.values.resize(rows, static_cast<int>(s.channels.size()));
  s.flags.resize(rows, static_cast<int>(s.channels.size()));
  for (int64_t r = 0; r < rows; ++r) {
    for (size_t k = 0; k < s.channels.size(); ++k) {
      s.values(r, static_cast<int>(k)) = t.value(frames.first + r, s.channels[k]);
      s.flags(r, static_cast<int>(k)) = t.flags(frames.first + r, s.channels[k]);
    }
  }
  return s;
}

// Writes saved samples into channels `to` (the saved ones when empty).
void Restore(const SavedSamples& s, TrackDocument* doc, const std::vector<int>& to = {}) {
  Trajectory& t = doc->tracks[static_cast<size_t>(s.camera)];
  const std::vector<int>& channels = to.empty() ? s.channels : to;
  FACEWORK_CHECK_EQ(channels.size(), s.channels.size());
  for (int64_t r = 0; r < s.values.rows(); ++r) {
    for (size_t k = 0; k < channels.size(); ++k) {
      const uint8_t flags = s.flags(r, static_cast<int>(k));
      const double value = s.values(r, static_cast<int>(k));
      if (!(flags & kSampleValid)) {
        t.SetInvalid(s.first + r, channels[k]);
      } else if (flags & kSampleFilled) {
        t.SetFilled(s.first + r, channels[k], value);
      } else {
        t.Set(s.first + r, channels[k], value);
      }
    }
  }
}

std::string RangeText(FrameRange frames) {
  return frames.first == frames.last ? StrCat(frames.first) : StrCat(frames.first, "-", frames.last);
}

int64_t ParseFrame(const std::string& text, const std::string& spec) {
  int64_t value = -1;
  const auto [end, error] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (error != std::errc() || end != text.data() + text.size() || value < 0) {
    throw Error(StrCat(Quote(spec), ": ", Quote(text), " is not a frame; expected FIRST-LAST, e.g. 100-200"));
  }
  return value;
}

FrameRange ParseRange(const std::string& text, const std::string& spec) {
  const std::vector<std::string> ends = Split(text, '-');
  if (ends.size() == 1) {
    const int64_t f = ParseFrame(ends[0], spec);
    return {f, f};
  }
  if (ends.size() != 2) throw Error(StrCat(Quote(spec), ": expected the frames as FIRST-LAST, e.g. 100-200"));
  return {ParseFrame(ends[0], spec), ParseFrame(ends[1], spec)};
}

}  // namespace

int TrackDocument::Camera(const std::string& id) const { return IndexOf(camera_ids, id, "camera"); }
int TrackDocument::Bead(const std::string& id) const { return IndexOf(bead_ids, id, "bead"); }

bool TrackDocument::operator==(const TrackDocument& other) const {
  return camera_ids == other.camera_ids && bead_ids == other.bead_ids && tracks == other.tracks;
}

TrackDocument ReadTrackDocument(const Session& session, const fs::path& folder) {
  TrackDocument doc;
  for (const SessionCamera& c : session.cameras) doc.camera_ids.push_back(c.id);
  doc.bead_ids = session.BeadIds();
  doc.tracks = ReadSessionTracks(session, folder);
  // Edits address a bead's channels by its index: the files must hold the
  // session's beads in order.
  const std::vector<std::string> expected = TrackChannelNames(doc.bead_ids);
  for (size_t c = 0; c < doc.tracks.size(); ++c) {
    if (doc.tracks[c].channel_names() != expected) {
      throw Error(StrCat((folder / (doc.camera_ids[c] + ".ftraj")).string(),
                         ": its channels are not the session's beads in order (<bead>.u, .v, .q); expected the "
                         "output of `facework track` for this session"));
    }
  }
  return doc;
}

void WriteTrackDocument(const TrackDocument& doc, const fs::path& folder) {
  CreateFolders(folder);
  for (size_t c = 0; c < doc.tracks.size(); ++c) {
    WriteTrajectoryBinary(doc.tracks[c], folder / (doc.camera_ids[c] + ".ftraj"), ValuePrecision::kFloat32);
  }
}

SwapBeadLabels::SwapBeadLabels(std::string camera, std::string bead_a, std::string bead_b, FrameRange frames)
    : camera_(std::move(camera)), bead_a_(std::move(bead_a)), bead_b_(std::move(bead_b)), frames_(frames) {}

void SwapBeadLabels::Apply(TrackDocument* doc) {
  const int camera = doc->Camera(camera_);
  const int a = doc->Bead(bead_a_), b = doc->Bead(bead_b_);
  if (a == b) throw Error(StrCat("swap: bead ", Quote(bead_a_), " twice; expected two different beads"));
  CheckRange(*doc, camera, frames_);
  const std::vector<int> channels_a = BeadChannels(a), channels_b = BeadChannels(b);
  std::vector<int> a_then_b = channels_a, b_then_a = channels_b;
  a_then_b.insert(a_then_b.end(), channels_b.begin(), channels_b.end());
  b_then_a.insert(b_then_a.end(), channels_a.begin(), channels_a.end());
  // The samples of a then b, written back as those of b then a.
  before_ = Save(*doc, camera, frames_, a_then_b);
  Restore(*before_, doc, b_then_a);
}

void SwapBeadLabels::Undo(TrackDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "Undo() without Apply()");
  Restore(*before_, doc);
  before_.reset();
}

std::string SwapBeadLabels::Text() const {
  return StrCat("Swap ", bead_a_, " and ", bead_b_, " in ", camera_, ", frames ", RangeText(frames_));
}

std::string SwapBeadLabels::Spec() const {
  return StrCat(camera_, ":", bead_a_, ":", bead_b_, ":", RangeText(frames_));
}

RemoveBeadSamples::RemoveBeadSamples(std::string camera, std::string bead, FrameRange frames)
    : camera_(std::move(camera)), bead_(std::move(bead)), frames_(frames) {}

void RemoveBeadSamples::Apply(TrackDocument* doc) {
  const int camera = doc->Camera(camera_);
  const int bead = doc->Bead(bead_);
  CheckRange(*doc, camera, frames_);
  const std::vector<int> channels = BeadChannels(bead);
  before_ = Save(*doc, camera, frames_, channels);
  Trajectory& t = doc->tracks[static_cast<size_t>(camera)];
  for (int64_t f = frames_.first; f <= frames_.last; ++f) {
    for (const int k : channels) t.SetInvalid(f, k);
  }
}

void RemoveBeadSamples::Undo(TrackDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "Undo() without Apply()");
  Restore(*before_, doc);
  before_.reset();
}

std::string RemoveBeadSamples::Text() const {
  return StrCat("Remove ", bead_, " from ", camera_, ", frames ", RangeText(frames_));
}

std::string RemoveBeadSamples::Spec() const { return StrCat(camera_, ":", bead_, ":", RangeText(frames_)); }

RestoreBeadSamples::RestoreBeadSamples(std::string camera, std::string bead, int64_t first, Trajectory::Matrix uvq)
    : camera_(std::move(camera)), bead_(std::move(bead)), first_(first), uvq_(std::move(uvq)) {
  FACEWORK_CHECK_EQ(uvq_.cols(), 3);
  FACEWORK_CHECK_GT(uvq_.rows(), 0);
}

void RestoreBeadSamples::Apply(TrackDocument* doc) {
  const int camera = doc->Camera(camera_);
  const int bead = doc->Bead(bead_);
  const FrameRange frames{first_, first_ + uvq_.rows() - 1};
  CheckRange(*doc, camera, frames);
  const Trajectory& t = doc->tracks[static_cast<size_t>(camera)];
  const std::vector<int> channels = BeadChannels(bead);
  for (int64_t f = frames.first; f <= frames.last; ++f) {
    for (const int k : channels) {
      if (t.IsValid(f, k)) {
        throw Error(StrCat("restore: ", bead_, " in ", camera_, " has a sample at frame ", f,
                           "; expected the gaps its removal left (the tracks changed since)"));
      }
    }
  }
  before_ = Save(*doc, camera, frames, channels);
  Trajectory& out = doc->tracks[static_cast<size_t>(camera)];
  for (int64_t r = 0; r < uvq_.rows(); ++r) {
    for (int k = 0; k < 3; ++k) {
      if (std::isfinite(uvq_(r, k))) out.Set(first_ + r, channels[static_cast<size_t>(k)], uvq_(r, k));
    }
  }
}

void RestoreBeadSamples::Undo(TrackDocument* doc) {
  FACEWORK_CHECK_MSG(before_.has_value(), "Undo() without Apply()");
  Restore(*before_, doc);
  before_.reset();
}

std::string RestoreBeadSamples::Text() const {
  return StrCat("Restore ", bead_, " in ", camera_, ", frames ", RangeText({first_, first_ + uvq_.rows() - 1}));
}

std::string RestoreBeadSamples::Spec() const {
  return StrCat(camera_, ":", bead_, ":", RangeText({first_, first_ + uvq_.rows() - 1}));
}

std::unique_ptr<TrackEdit> ParseSwapSpec(const std::string& spec) {
  const std::vector<std::string> parts = Split(spec, ':');
  if (parts.size() != 4 || parts[0].empty() || parts[1].empty() || parts[2].empty()) {
    throw Error(StrCat(Quote(spec), ": expected CAMERA:BEAD_A:BEAD_B:FIRST-LAST, e.g. cam1:b012:b013:100-200"));
  }
  return std::make_unique<SwapBeadLabels>(parts[0], parts[1], parts[2], ParseRange(parts[3], spec));
}

std::unique_ptr<TrackEdit> ParseRemoveSpec(const std::string& spec) {
  const std::vector<std::string> parts = Split(spec, ':');
  if (parts.size() != 3 || parts[0].empty() || parts[1].empty()) {
    throw Error(StrCat(Quote(spec), ": expected CAMERA:BEAD:FIRST-LAST, e.g. cam1:b012:100-200"));
  }
  return std::make_unique<RemoveBeadSamples>(parts[0], parts[1], ParseRange(parts[2], spec));
}

}  // namespace facework
