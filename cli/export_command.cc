// facework export units: a unit inventory for concatenative synthesis from
// gestural and acoustic label files and articulatory trajectories.
#include <filesystem>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>
#include <vector>

#include "cli/command.h"
#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "core/trajectory_io.h"
#include "segmentation/tier_io.h"
#include "segmentation/unit_inventory.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

struct ExportUnitsOptions {
  CommonOptions common;
  std::string list;
  std::string gestural_dir;
  std::string acoustic_dir;
  std::string trajectories_dir;
  std::string trajectory;
  std::string gestural_tier;
  std::string acoustic_tier;
  std::vector<std::string> skip;
  bool unit_files = false;
};

// One utterance's input files.
struct UtteranceFiles {
  std::string id;
  fs::path gestural;
  fs::path acoustic;
  fs::path trajectory;
};

bool IsLabelFile(const fs::path& path) {
  try {
    const TierFormat f = TierFormatFromPath(path);
    return f != TierFormat::kMlf && f != TierFormat::kCsv;  // CSV in a label folder is ambiguous; MLF is many files
  } catch (const Error&) {
    return false;
  }
}

// The file in `dir` whose stem is `stem` and whose extension `accept` takes.
std::optional<fs::path> FindByStem(const fs::path& dir, const std::string& stem, bool (*accept)(const fs::path&)) {
  std::optional<fs::path> found;
  for (const fs::directory_entry& e : fs::directory_iterator(dir)) {
    if (!e.is_regular_file() || e.path().stem().string() != stem || !accept(e.path())) continue;
    if (found) {
      throw Error(StrCat(dir.string(), ": expected one file for utterance ", Quote(stem), ", got ",
                         found->filename().string(), " and ", e.path().filename().string()));
    }
    found = e.path();
  }
  return found;
}

bool IsTrajectoryFile(const fs::path& path) {
  const std::string ext = path.extension().string();
  return ext == ".ftraj" || ext == ".csv";
}

void CheckFolder(const std::string& folder, const char* option) {
  std::error_code ec;
  if (!fs::is_directory(folder, ec)) throw Error(StrCat(option, " ", folder, ": expected a folder, got none"));
}

// Utterances from the three folders, by the stems of the gestural files.
std::vector<UtteranceFiles> FilesFromFolders(const ExportUnitsOptions& o) {
  CheckFolder(o.gestural_dir, "--gestural");
  const std::string acoustic_dir = o.acoustic_dir.empty() ? o.gestural_dir : o.acoustic_dir;
  CheckFolder(acoustic_dir, "--acoustic");
  if (o.trajectory.empty()) CheckFolder(o.trajectories_dir, "--trajectories");
  std::map<std::string, fs::path> gestural;  // sorted by id
  for (const fs::directory_entry& e : fs::directory_iterator(o.gestural_dir)) {
    if (!e.is_regular_file() || !IsLabelFile(e.path())) continue;
    const std::string id = e.path().stem().string();
    if (!gestural.emplace(id, e.path()).second) {
      throw Error(StrCat(o.gestural_dir, ": expected one label file for utterance ", Quote(id), ", got ",
                         gestural[id].filename().string(), " and ", e.path().filename().string()));
    }
  }
  if (gestural.empty()) {
    throw Error(
        StrCat("--gestural ", o.gestural_dir, ": expected label files (.TextGrid, .lab, .eaf, .json), got none"));
  }
  std::vector<UtteranceFiles> files;
  for (const auto& [id, path] : gestural) {
    UtteranceFiles f{id, path, path, o.trajectory};
    if (!o.acoustic_dir.empty()) {
      const std::optional<fs::path> a = FindByStem(acoustic_dir, id, IsLabelFile);
      if (!a) throw Error(StrCat("--acoustic ", acoustic_dir, ": expected a label file for utterance ", Quote(id)));
      f.acoustic = *a;
    }
    if (o.trajectory.empty()) {
      const std::optional<fs::path> t = FindByStem(o.trajectories_dir, id, IsTrajectoryFile);
      if (!t) {
        throw Error(StrCat("--trajectories ", o.trajectories_dir, ": expected ", id, ".ftraj or ", id, ".csv"));
      }
      f.trajectory = *t;
    }
    files.push_back(std::move(f));
  }
  return files;
}

// Utterances from a list file: a CSV with the header
// utterance,gestural,acoustic,trajectory; relative paths are relative to it.
std::vector<UtteranceFiles> FilesFromList(const ExportUnitsOptions& o) {
  const fs::path list = o.list;
  const fs::path base = list.parent_path();
  const std::string text = ReadFile(list);
  std::vector<UtteranceFiles> files;
  int line_number = 0;
  for (std::string line : Split(text, '\n')) {
    ++line_number;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    const std::string_view trimmed = Trim(line);
    if (trimmed.empty() || trimmed[0] == '#') continue;
    const std::vector<std::string> fields = Split(trimmed, ',');
    if (files.empty() && fields.size() == 4 && fields[0] == "utterance") continue;  // the header
    if (fields.size() != 4 && !(fields.size() == 3 && !o.trajectory.empty())) {
      throw Error(StrCat(list.string(), ":", line_number,
                         ": expected utterance,gestural,acoustic,trajectory (4 fields; 3 with --trajectory), got ",
                         fields.size(), " fields"));
    }
    const auto resolve = [&](const std::string& p) {
      const fs::path path = std::string(Trim(p));
      return path.is_absolute() ? path : base / path;
    };
    UtteranceFiles f;
    f.id = std::string(Trim(fields[0]));
    f.gestural = resolve(fields[1]);
    f.acoustic = resolve(fields[2]);
    f.trajectory = fields.size() == 4 && !Trim(fields[3]).empty() ? resolve(fields[3]) : fs::path(o.trajectory);
    if (f.trajectory.empty()) {
      throw Error(StrCat(list.string(), ":", line_number, ": expected a trajectory file (or --trajectory), got none"));
    }
    files.push_back(std::move(f));
  }
  if (files.empty()) throw Error(StrCat(list.string(), ": expected at least one utterance, got none"));
  return files;
}

// The tier named, else the first of `preferred` present, else the only
// interval tier.
const IntervalTier& Tier(const TierDocument& doc, const fs::path& path, const std::string& name,
                         const std::vector<std::string>& preferred, const char* option) {
  std::vector<std::string> names;
  for (size_t t = 0; t < doc.num_tiers(); ++t) names.push_back(Quote(doc.TierName(t)));
  const std::string got = names.empty() ? std::string("none") : Join(names, ", ");
  if (!name.empty()) {
    if (const IntervalTier* tier = doc.FindIntervalTier(name)) return *tier;
    throw Error(StrCat(path.string(), ": expected an interval tier ", Quote(name), " (", option, "), got tiers ", got));
  }
  for (const std::string& p : preferred) {
    if (const IntervalTier* tier = doc.FindIntervalTier(p)) return *tier;
  }
  size_t intervals = 0;
  const IntervalTier* only = nullptr;
  for (size_t t = 0; t < doc.num_tiers(); ++t) {
    if (doc.IsIntervalTier(t)) {
      ++intervals;
      only = &doc.interval_tier(t);
    }
  }
  if (intervals == 1) return *only;
  throw Error(StrCat(path.string(), ": expected an interval tier ", Join(preferred, " or "),
                     " or a single interval tier (choose it with ", option, "), got tiers ", got));
}

void RunExportUnits(const ExportUnitsOptions& o) {
  if (o.list.empty() == o.gestural_dir.empty()) {
    throw Error(
        "export units: expected the inputs as either --list FILE or --gestural DIR (with --acoustic and "
        "--trajectories or --trajectory), got both or neither");
  }
  const std::vector<UtteranceFiles> files = o.list.empty() ? FilesFromFolders(o) : FilesFromList(o);
  std::map<std::string, Trajectory> trajectories;  // a session-wide file is read once
  std::vector<InventoryUtterance> utterances;
  for (const UtteranceFiles& f : files) {
    InventoryUtterance u;
    u.id = f.id;
    const TierDocument gestural = ReadTiers(f.gestural);
    u.gestural = Tier(gestural, f.gestural, o.gestural_tier, {"gestural"}, "--gestural-tier");
    const TierDocument acoustic = f.acoustic == f.gestural ? gestural : ReadTiers(f.acoustic);
    u.acoustic = Tier(acoustic, f.acoustic, o.acoustic_tier, {"phones", "acoustic"}, "--acoustic-tier");
    const std::string key = f.trajectory.string();
    if (!trajectories.count(key)) trajectories.emplace(key, ReadTrajectory(f.trajectory));
    u.trajectory = trajectories.at(key);
    utterances.push_back(std::move(u));
  }
  UnitInventoryOptions options;
  options.skip_labels = std::set<std::string>(o.skip.begin(), o.skip.end());
  options.unit_trajectory_files = o.unit_files;
  const UnitInventory inventory = BuildUnitInventory(utterances, options);
  WriteUnitInventory(inventory, o.common.out, options);
  Say(o.common, StrCat("export units: ", inventory.units.size(), " units from ", inventory.utterances.size(),
                       inventory.utterances.size() == 1 ? " utterance" : " utterances", " written to ", o.common.out,
                       " (units.json, units.csv, trajectories/, textgrids/, gestural.mlf)"));
}

}  // namespace

void AddExportCommands(CLI::App* app) {
  // `export` itself writes the 3-D beads (capture_commands.cc); `export units`
  // the unit inventory.
  CLI::App* exporter = ExportCommand(app);
  auto o = std::make_shared<ExportUnitsOptions>();
  CLI::App* units = exporter->add_subcommand(
      "units",
      "Build a unit inventory for concatenative synthesis (docs/unit-inventory.md): one unit per gestural segment "
      "with its acoustic segment, context and trajectory slice. Inputs: --list FILE, or --gestural DIR with "
      "--acoustic DIR and --trajectories DIR, matched by file stem (the utterance id)");
  units->add_option("--out", o->common.out, "Folder to write the inventory to")->required();
  units->add_option("--list", o->list,
                    "CSV with the header utterance,gestural,acoustic,trajectory, one utterance per row (paths "
                    "relative to the list)");
  units->add_option("--gestural", o->gestural_dir, "Folder of gestural label files (<utterance>.TextGrid, .lab, ...)");
  units->add_option("--acoustic", o->acoustic_dir,
                    "Folder of acoustic label files, same stems (default: the gestural files themselves)");
  units->add_option("--trajectories", o->trajectories_dir, "Folder of trajectories <utterance>.ftraj or .csv");
  units->add_option("--trajectory", o->trajectory,
                    "One trajectory (.ftraj or .csv) for every utterance, e.g. a session's truth/params.ftraj");
  units->add_option("--gestural-tier", o->gestural_tier,
                    "Tier of the gestural files (default: gestural, else the only interval tier)");
  units->add_option("--acoustic-tier", o->acoustic_tier,
                    "Tier of the acoustic files (default: phones, else acoustic, else the only interval tier)");
  units->add_option("--skip", o->skip, "Labels that make no unit (still used as context), comma-separated, e.g. _")
      ->delimiter(',');
  units->add_flag("--unit-files", o->unit_files, "Also write each unit's trajectory as units/<utterance>_<nnnn>.ftraj");
  AddCommonOptions(units, &o->common, false);
  units->callback([o]() { RunExportUnits(*o); });
}

}  // namespace facework
