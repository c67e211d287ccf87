#include "segmentation/unit_inventory.h"

#include <algorithm>
#include <cstdio>
#include <map>
#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "segmentation/mlf_io.h"
#include "segmentation/textgrid_io.h"
#include "segmentation/tier_comparison.h"
#include "segmentation/tier_csv_io.h"

namespace facework {
namespace {

bool IsFileNameId(const std::string& id) {
  if (id.empty() || id == "." || id == "..") return false;
  for (const char c : id) {
    const bool ok =
        (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_' || c == '-' || c == '.';
    if (!ok) return false;
  }
  return true;
}

int64_t Frame(const TimeBase& time_base, double t_s, int64_t num_frames) {
  return std::clamp<int64_t>(time_base.NearestFrame(t_s), 0, num_frames);
}

std::string TrajectoryFile(const std::string& id) { return "trajectories/" + id + ".ftraj"; }

std::string UnitFile(const InventoryUnit& unit) {
  char index[16];
  std::snprintf(index, sizeof(index), "%04zu", unit.index);
  return "units/" + unit.utterance + "_" + index + ".ftraj";
}

}  // namespace

std::string InventoryUnit::Id() const { return StrCat(utterance, ":", index); }

UnitInventory BuildUnitInventory(const std::vector<InventoryUtterance>& utterances,
                                 const UnitInventoryOptions& options) {
  UnitInventory inventory;
  std::set<std::string> ids;
  for (const InventoryUtterance& u : utterances) {
    const std::string where = StrCat("utterance ", Quote(u.id), ": ");
    if (!IsFileNameId(u.id)) {
      throw Error(StrCat(where, "expected an id of letters, digits, '_', '-' and '.' (it names files)"));
    }
    if (!ids.insert(u.id).second) throw Error(StrCat(where, "expected each utterance once, got it twice"));
    try {
      CompareTiers(u.acoustic, u.gestural);  // same label sequence, non-empty
    } catch (const Error& e) {
      throw Error(where + e.what());
    }
    const Trajectory& traj = u.trajectory;
    if (inventory.utterances.empty()) {
      inventory.rate_hz = traj.time_base().rate_hz();
      inventory.channel_names = traj.channel_names();
    } else if (traj.time_base().rate_hz() != inventory.rate_hz || traj.channel_names() != inventory.channel_names) {
      throw Error(StrCat(where, "expected a trajectory at ", FormatDouble(inventory.rate_hz), " Hz with channels ",
                         Join(inventory.channel_names, ","), " like the first utterance's, got ",
                         FormatDouble(traj.time_base().rate_hz()), " Hz with ", Join(traj.channel_names(), ",")));
    }
    InventoryUtteranceData data;
    data.id = u.id;
    data.start_s = std::min(u.gestural.start_s(), u.acoustic.start_s());
    data.end_s = std::max(u.gestural.end_s(), u.acoustic.end_s());
    data.gestural = u.gestural;
    // Frames sampled within [start_s, end_s], tolerating one missing frame
    // period at either end.
    const TimeBase& tb = traj.time_base();
    const int64_t first = tb.CeilFrame(data.start_s);
    const int64_t last = tb.FloorFrame(data.end_s);
    if (first < -1 || last > traj.num_frames() || traj.num_frames() == 0) {
      throw Error(StrCat(where, "expected a trajectory covering ", FormatDouble(data.start_s), " to ",
                         FormatDouble(data.end_s), " s, got one of ", traj.num_frames(), " frames from ",
                         FormatDouble(tb.SecondsAt(0)), " s at ", FormatDouble(tb.rate_hz()), " Hz"));
    }
    const int64_t begin = std::clamp<int64_t>(first, 0, traj.num_frames());
    const int64_t end = std::clamp<int64_t>(last + 1, begin, traj.num_frames());
    data.trajectory = traj.Slice(begin, end);
    const TimeBase& slice_tb = data.trajectory.time_base();
    const int64_t n = data.trajectory.num_frames();
    for (size_t i = 0; i < u.gestural.size(); ++i) {
      const Interval& g = u.gestural[i];
      if (options.skip_labels.count(g.label)) continue;
      const Interval& a = u.acoustic[i];
      InventoryUnit unit;
      unit.utterance = u.id;
      unit.index = i;
      unit.label = g.label;
      unit.left_context = i > 0 ? u.gestural[i - 1].label : "";
      unit.right_context = i + 1 < u.gestural.size() ? u.gestural[i + 1].label : "";
      unit.gestural_start_s = g.start_s;
      unit.gestural_end_s = g.end_s;
      unit.acoustic_start_s = a.start_s;
      unit.acoustic_end_s = a.end_s;
      unit.gestural_start_frame = Frame(slice_tb, g.start_s, n);
      unit.gestural_end_frame = Frame(slice_tb, g.end_s, n);
      unit.acoustic_start_frame = Frame(slice_tb, a.start_s, n);
      unit.acoustic_end_frame = Frame(slice_tb, a.end_s, n);
      inventory.units.push_back(std::move(unit));
    }
    inventory.utterances.push_back(std::move(data));
  }
  return inventory;
}

Trajectory UnitTrajectory(const UnitInventory& inventory, const InventoryUnit& unit) {
  for (const InventoryUtteranceData& u : inventory.utterances) {
    if (u.id == unit.utterance) return u.trajectory.Slice(unit.gestural_start_frame, unit.gestural_end_frame);
  }
  throw Error(StrCat("unit ", Quote(unit.Id()), ": expected its utterance in the inventory, found none"));
}

std::string FormatUnitsCsv(const UnitInventory& inventory) {
  std::string out =
      "unit_id,utterance,index,label,left,right,gestural_start_s,gestural_end_s,acoustic_start_s,acoustic_end_s,"
      "gestural_start_frame,gestural_end_frame,acoustic_start_frame,acoustic_end_frame,trajectory_file\n";
  for (const InventoryUnit& u : inventory.units) {
    out += StrCat(FormatCsvField(u.Id()), ",", FormatCsvField(u.utterance), ",", u.index, ",", FormatCsvField(u.label),
                  ",", FormatCsvField(u.left_context), ",", FormatCsvField(u.right_context), ",",
                  FormatPraatNumber(u.gestural_start_s), ",", FormatPraatNumber(u.gestural_end_s), ",",
                  FormatPraatNumber(u.acoustic_start_s), ",", FormatPraatNumber(u.acoustic_end_s), ",",
                  u.gestural_start_frame, ",", u.gestural_end_frame, ",", u.acoustic_start_frame, ",",
                  u.acoustic_end_frame, ",", TrajectoryFile(u.utterance), "\n");
  }
  return out;
}

void WriteUnitInventory(const UnitInventory& inventory, const std::filesystem::path& out,
                        const UnitInventoryOptions& options) {
  // Everything that can fail on content is formatted before any file is written.
  std::vector<MlfEntry> mlf;
  std::vector<std::string> textgrids;
  for (const InventoryUtteranceData& u : inventory.utterances) {
    TierDocument doc(u.start_s, u.end_s);
    doc.AddTier(u.gestural);
    textgrids.push_back(FormatTextGrid(doc, TextGridFormat::kLong));
    mlf.push_back(MlfEntry{MlfPattern(u.id), std::move(doc)});
  }
  const std::string mlf_text = FormatMlf(mlf);
  const std::string csv = FormatUnitsCsv(inventory);

  nlohmann::ordered_json json;
  json["format"] = "facework-unit-inventory";
  json["format_version"] = 1;
  json["rate_hz"] = inventory.rate_hz;
  json["channels"] = inventory.channel_names;
  json["frame_rule"] = "nearest frame, end exclusive";
  nlohmann::ordered_json utterances = nlohmann::ordered_json::array();
  for (const InventoryUtteranceData& u : inventory.utterances) {
    utterances.push_back({{"id", u.id},
                          {"start_s", u.start_s},
                          {"end_s", u.end_s},
                          {"trajectory", TrajectoryFile(u.id)},
                          {"num_frames", u.trajectory.num_frames()},
                          {"first_frame_s", u.trajectory.time_base().SecondsAt(0)},
                          {"textgrid", "textgrids/" + u.id + ".TextGrid"},
                          {"mlf_pattern", MlfPattern(u.id)}});
  }
  json["utterances"] = std::move(utterances);
  std::map<std::string, size_t> segments;  // utterance -> number of segments
  for (const InventoryUtteranceData& u : inventory.utterances) segments[u.id] = u.gestural.size();
  nlohmann::ordered_json units = nlohmann::ordered_json::array();
  for (const InventoryUnit& u : inventory.units) {
    nlohmann::ordered_json unit = {
        {"id", u.Id()},
        {"utterance", u.utterance},
        {"index", u.index},
        {"label", u.label},
        // No neighbour (at an utterance's start or end) is null, not "".
        {"left", u.index == 0 ? nlohmann::ordered_json() : nlohmann::ordered_json(u.left_context)},
        {"right",
         u.index + 1 == segments.at(u.utterance) ? nlohmann::ordered_json() : nlohmann::ordered_json(u.right_context)},
        {"gestural",
         {{"start_s", u.gestural_start_s},
          {"end_s", u.gestural_end_s},
          {"start_frame", u.gestural_start_frame},
          {"end_frame", u.gestural_end_frame}}},
        {"acoustic",
         {{"start_s", u.acoustic_start_s},
          {"end_s", u.acoustic_end_s},
          {"start_frame", u.acoustic_start_frame},
          {"end_frame", u.acoustic_end_frame}}},
        {"trajectory",
         {{"file", TrajectoryFile(u.utterance)},
          {"begin_frame", u.gestural_start_frame},
          {"end_frame", u.gestural_end_frame}}}};
    if (options.unit_trajectory_files) unit["unit_file"] = UnitFile(u);
    units.push_back(std::move(unit));
  }
  json["units"] = std::move(units);
  std::string json_text;
  try {
    json_text = json.dump(1) + "\n";
  } catch (const nlohmann::json::exception& e) {
    throw Error(StrCat((out / "units.json").string(), ": expected labels of valid UTF-8, got an error: ", e.what()));
  }

  CreateFolders(out / "trajectories");
  for (const InventoryUtteranceData& u : inventory.utterances) {
    WriteTrajectoryBinary(u.trajectory, out / TrajectoryFile(u.id));
  }
  if (options.unit_trajectory_files) {
    CreateFolders(out / "units");
    for (const InventoryUnit& u : inventory.units)
      WriteTrajectoryBinary(UnitTrajectory(inventory, u), out / UnitFile(u));
  }
  CreateFolders(out / "textgrids");
  for (size_t i = 0; i < inventory.utterances.size(); ++i) {
    WriteFileAtomically(out / "textgrids" / (inventory.utterances[i].id + ".TextGrid"), textgrids[i]);
  }
  WriteFileAtomically(out / "gestural.mlf", mlf_text);
  WriteFileAtomically(out / "units.csv", csv);
  WriteFileAtomically(out / "units.json", json_text);
}

}  // namespace facework
