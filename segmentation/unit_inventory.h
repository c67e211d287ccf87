#ifndef FACEWORK_SEGMENTATION_UNIT_INVENTORY_H_
#define FACEWORK_SEGMENTATION_UNIT_INVENTORY_H_

#include <cstdint>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include "core/trajectory.h"
#include "segmentation/tier.h"

namespace facework {

// A unit inventory for concatenative synthesis of facial motion: one unit per
// segment of the gestural segmentation, with its acoustic counterpart, its
// phonetic context and its articulatory trajectory. docs/unit-inventory.md
// describes the files for users of a synthesizer.
//
// Frames. Every frame number is an index into the utterance's trajectory
// as stored in the inventory (trajectories/<utterance>.ftraj), whose frame 0
// is the first frame sampled at or after the utterance's start. A time t
// becomes the frame sampled nearest to it (TimeBase::NearestFrame, halves
// away from zero), clamped to [0, num_frames]; end frames are exclusive. So
// the units of an utterance tile its trajectory: a unit's frames are
// [gestural_start_frame, gestural_end_frame), and the next unit starts at
// this unit's end frame. A unit shorter than half a frame has no frames.

// The inputs for one utterance.
struct InventoryUtterance {
  // Names the files of the utterance: letters, digits, '_', '-' and '.'.
  std::string id;
  // The gestural and the acoustic segmentation, with the same label
  // sequence (matched as CompareTiers matches them).
  IntervalTier gestural;
  IntervalTier acoustic;
  // The articulatory trajectory over (at least) the utterance, on the same
  // clock as the tiers; it may cover a whole session, and is cut to the
  // utterance.
  Trajectory trajectory;
};

// One unit.
struct InventoryUnit {
  std::string utterance;
  size_t index = 0;  // 0-based segment number in the utterance's gestural tier
  std::string label;
  std::string left_context;   // label of the previous segment; "" at the utterance start
  std::string right_context;  // label of the next segment; "" at the utterance end
  double gestural_start_s = 0, gestural_end_s = 0;
  double acoustic_start_s = 0, acoustic_end_s = 0;
  int64_t gestural_start_frame = 0, gestural_end_frame = 0;
  int64_t acoustic_start_frame = 0, acoustic_end_frame = 0;

  // "<utterance>:<index>", unique in an inventory.
  std::string Id() const;
};

// One utterance of a built inventory.
struct InventoryUtteranceData {
  std::string id;
  double start_s = 0;  // the utterance's range: both tiers together
  double end_s = 0;
  Trajectory trajectory;  // cut to the utterance (frame 0 as above)
  IntervalTier gestural;  // as given
};

struct UnitInventoryOptions {
  // Labels that make no unit (e.g. {"_"} to leave out pauses); they still
  // serve as context. Empty: every segment is a unit.
  std::set<std::string> skip_labels;
  // Also write each unit's trajectory slice as units/<utterance>_<index>.ftraj
  // (index in 4 digits); the slices are in any case given as frame ranges.
  bool unit_trajectory_files = false;
};

struct UnitInventory {
  double rate_hz = 0;
  std::vector<std::string> channel_names;
  std::vector<InventoryUtteranceData> utterances;
  std::vector<InventoryUnit> units;
};

// Builds the inventory. Throws facework::Error naming the utterance if an id
// is not a valid file name or repeats, the tiers' label sequences differ
// (see CompareTiers), a tier is empty, the trajectories differ in rate or
// channels, or a trajectory misses more than one frame period of its
// utterance at either end.
UnitInventory BuildUnitInventory(const std::vector<InventoryUtterance>& utterances,
                                 const UnitInventoryOptions& options = {});

// The trajectory slice of a unit: frames [gestural_start_frame,
// gestural_end_frame) of its utterance's trajectory, keeping their times.
// Throws facework::Error if the unit's utterance is not in the inventory.
Trajectory UnitTrajectory(const UnitInventory& inventory, const InventoryUnit& unit);

// Writes the inventory into folder `out` (created if needed):
//   units.json, units.csv       the units (docs/unit-inventory.md)
//   trajectories/<id>.ftraj     each utterance's trajectory (binary, float64)
//   units/<id>_<nnnn>.ftraj     with options.unit_trajectory_files
//   gestural.mlf                every gestural tier, pattern "*/<id>.lab"
//   textgrids/<id>.TextGrid     each gestural tier over the utterance range
// Every file is written atomically and units.json last, so a folder with a
// units.json holds a complete inventory. Throws facework::Error naming the
// file on failure, and what the MLF writer throws (e.g. a segment shorter
// than 100 ns).
void WriteUnitInventory(const UnitInventory& inventory, const std::filesystem::path& out,
                        const UnitInventoryOptions& options = {});

// The units as the text of units.csv.
std::string FormatUnitsCsv(const UnitInventory& inventory);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_UNIT_INVENTORY_H_
