#include "capture/hand_labels.h"

#include <algorithm>
#include <cmath>
#include <map>
#include <tuple>
#include <utility>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr char kHeader[] = "frame,camera,bead,u,v";

}  // namespace

HandLabels ParseHandLabels(std::string_view text, const std::string& source, const Session& session) {
  HandLabels out;
  out.source = source;
  std::map<std::tuple<int64_t, int, int>, int> line_of;  // (frame, camera, bead) -> line
  bool header = false;
  int line_number = 0;
  for (const std::string& raw : Split(text, '\n')) {
    ++line_number;
    const std::string_view line = Trim(raw);
    if (line.empty() || line.front() == '#') continue;
    const std::string where = StrCat(source, ":", line_number, ": ");
    if (!header) {
      if (line != kHeader) throw Error(StrCat(where, "expected the header \"", kHeader, "\", found ", Quote(line)));
      header = true;
      continue;
    }
    const std::vector<std::string> fields = Split(line, ',');
    if (fields.size() != 5) {
      throw Error(StrCat(where, fields.size(), " fields; expected 5 (", kHeader, ")"));
    }
    int64_t frame = -1;
    if (!ParseNumber(fields[0], &frame) || frame < 0) {
      throw Error(StrCat(where, "frame ", Quote(fields[0]), " is not a frame number (an integer >= 0)"));
    }
    HandLabel label;
    label.frame = frame;
    label.line = line_number;
    const SessionCamera* found = session.FindCamera(std::string(Trim(fields[1])));
    if (found == nullptr) {
      std::vector<std::string> camera_ids;
      for (const SessionCamera& c : session.cameras) camera_ids.push_back(c.id);
      throw Error(StrCat(where, "camera ", Quote(Trim(fields[1])), " is not a camera of the session (",
                         Join(camera_ids, ", "), ")"));
    }
    label.camera = static_cast<int>(found - session.cameras.data());
    label.bead = session.BeadIndex(std::string(Trim(fields[2])));
    if (label.bead < 0) throw Error(StrCat(where, "bead ", Quote(Trim(fields[2])), " is not a bead of the session"));
    const SessionCamera& camera = *found;
    for (int axis = 0; axis < 2; ++axis) {
      double& value = label.pixel[axis];
      const int size = axis == 0 ? camera.width : camera.height;
      if (!ParseNumber(fields[3 + axis], &value) || !std::isfinite(value) || value < -0.5 || value > size - 0.5) {
        throw Error(StrCat(where, axis == 0 ? "u " : "v ", Quote(fields[3 + axis]), " is not a pixel of camera ",
                           camera.id, "'s ", camera.width, "x", camera.height, " image; expected a number in [-0.5, ",
                           size - 0.5, "]"));
      }
    }
    const auto [it, inserted] = line_of.emplace(std::make_tuple(frame, label.camera, label.bead), line_number);
    if (!inserted) {
      throw Error(StrCat(where, "bead ", session.beads[label.bead].id, " is labelled in camera ", camera.id,
                         " of frame ", frame, " already (line ", it->second, ")"));
    }
    out.labels.push_back(label);
  }
  if (!header) throw Error(StrCat(source, ": empty; expected the header \"", kHeader, "\" and labels"));
  if (out.labels.empty()) throw Error(StrCat(source, ": no labels after the header; expected rows of ", kHeader));
  return out;
}

std::vector<int64_t> HandLabels::Frames() const {
  std::vector<int64_t> frames;
  for (const HandLabel& label : labels) frames.push_back(label.frame);
  std::sort(frames.begin(), frames.end());
  frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
  return frames;
}

HandLabels ReadHandLabels(const std::filesystem::path& path, const Session& session) {
  return ParseHandLabels(ReadFile(path), path.string(), session);
}

std::vector<std::vector<int>> SnapHandLabels(const HandLabels& hand, int64_t frame, const Session& session,
                                             const std::vector<std::vector<BeadDetection>>& found, double snap_px) {
  FACEWORK_CHECK_EQ(found.size(), session.cameras.size());
  std::vector<std::vector<int>> labels(found.size(), std::vector<int>(session.beads.size(), -1));
  std::map<std::pair<int, int>, const HandLabel*> taken;  // (camera, detection) -> its label
  for (const HandLabel& label : hand.labels) {
    if (label.frame != frame) continue;
    const BeadSpec& bead = session.beads[label.bead];
    const int colour = session.PaletteIndex(bead.colour);
    const std::vector<BeadDetection>& candidates = found[label.camera];
    int best = -1;
    double best_distance = snap_px;
    for (size_t d = 0; d < candidates.size(); ++d) {
      const double distance = (candidates[d].centre_px - label.pixel).norm();
      if (candidates[d].colour == colour && distance <= best_distance) {
        best = static_cast<int>(d);
        best_distance = distance;
      }
    }
    const std::string where =
        StrCat(hand.source, ":", label.line, ": bead ", bead.id, " in camera ", session.cameras[label.camera].id,
               " at (", label.pixel.x(), ", ", label.pixel.y(), ") in frame ", frame);
    if (best < 0) {
      throw Error(
          StrCat(where, ": no ", bead.colour, " bead detected within ", snap_px, " px; expected a click on the bead"));
    }
    const auto [it, inserted] = taken.emplace(std::make_pair(label.camera, best), &label);
    if (!inserted) {
      throw Error(StrCat(where, ": the detection there is labelled ", session.beads[it->second->bead].id,
                         " already (line ", it->second->line, ")"));
    }
    labels[label.camera][label.bead] = best;
  }
  return labels;
}

}  // namespace facework
