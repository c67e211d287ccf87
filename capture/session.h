#ifndef FACEWORK_CAPTURE_SESSION_H_
#define FACEWORK_CAPTURE_SESSION_H_

#include <array>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace facework {

// Version of session.json this build reads and writes (docs/session-format.md).
inline constexpr int kSessionFormatVersion = 1;

// Where a camera's frames come from: a video file, or an image sequence given
// as a printf pattern with one integer field ("cam0/frame_%05d.png").
struct MediaSource {
  enum class Kind { kVideo, kImageSequence };
  Kind kind = Kind::kVideo;
  // As written in session.json, relative to the session folder (or absolute).
  std::string path;
  // Image sequences: the index of the first frame and the number of frames.
  int64_t first_index = 0;
  int64_t num_frames = 0;

  // The file of frame `index` of an image sequence (first_index + index).
  std::string ImagePath(int64_t index) const;
};

// One synchronised camera of the session.
struct SessionCamera {
  std::string id;
  MediaSource footage;
  double fps = 0.0;
  int width = 0;
  int height = 0;
  // Session-clock time [s] at which this camera's frame 0 was exposed.
  double time_offset_s = 0.0;
};

// The calibration target shown in the calibration footage.
struct BoardSpec {
  enum class Type { kChessboard, kCharuco };
  Type type = Type::kCharuco;
  int squares_x = 0;  // squares along the board's x axis
  int squares_y = 0;
  double square_size_m = 0.0;
  double marker_size_m = 0.0;  // ChArUco only
  std::string dictionary;      // ChArUco only: an OpenCV name, e.g. "DICT_4X4_50"
};

struct CalibrationSpec {
  BoardSpec board;
  // One entry per camera id: that camera's view of the board.
  std::vector<std::pair<std::string, MediaSource>> footage;
  // A calibration file given with the session (relative path), if any;
  // otherwise the calibrate step writes derived/calibration.json.
  std::optional<std::string> file;
};

// One utterance: a time range on the session clock and its acoustic labels.
struct Utterance {
  std::string id;
  double start_s = 0.0;
  double end_s = 0.0;
  std::string labels;  // Praat TextGrid or HTK .lab, relative path
};

// A named bead colour and its nominal sRGB (the detector learns the real one).
struct PaletteColour {
  std::string name;
  std::array<int, 3> rgb{};
};

// One bead glued on the face.
struct BeadSpec {
  std::string id;      // stable id, e.g. "b017"
  std::string name;    // readable name, e.g. "upper_lip_outer_3"
  std::string colour;  // a palette colour name
  std::string region;  // one of kBeadRegions
  bool rigid = false;  // on a part of the head that does not deform (pose)
  // Where the bead was meant to go on a generic head [m], in any head frame
  // shared by all beads (the gluing chart). Optional; tracking registers
  // these positions (similarity + colour) to the first frames' unlabelled
  // 3-D points to label the beads. It needs only be right to a few mm.
  std::optional<std::array<double, 3>> nominal_m;
};

// The face regions a bead may belong to.
const std::vector<std::string>& BeadRegions();

// A recording session: what a real recording holds, never ground truth.
struct Session {
  int format_version = kSessionFormatVersion;
  std::string name;
  // Absolute folder of session.json; every relative path is resolved here.
  std::filesystem::path directory;
  std::vector<SessionCamera> cameras;
  CalibrationSpec calibration;
  std::optional<std::string> audio;  // relative path of a WAV file
  std::vector<Utterance> utterances;
  std::vector<PaletteColour> palette;
  std::vector<BeadSpec> beads;
  std::string derived = "derived";  // where the pipeline writes

  std::filesystem::path Resolve(const std::string& relative) const;
  std::filesystem::path DerivedDir() const { return Resolve(derived); }
  const SessionCamera* FindCamera(const std::string& id) const;
  int BeadIndex(const std::string& id) const;        // -1 if absent
  std::vector<std::string> BeadIds() const;          // in bead order
  int PaletteIndex(const std::string& name) const;   // -1 if absent
};

// Loads and validates <dir>/session.json (or the given .json file). Every
// problem throws facework::Error naming the file, the JSON pointer, what was
// expected and what was found; the first problem met is reported. Checks:
// field types and required fields, unknown fields, value ranges, unique ids,
// palette and region references, utterance ranges, and that every referenced
// file exists (videos, first and last image of each sequence, label files,
// audio, the calibration file).
Session LoadSession(const std::filesystem::path& dir_or_file);

// Writes session.json into session.directory atomically. Paths are written
// as they are in the struct (relative to the session folder).
void WriteSession(const Session& session);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_SESSION_H_
