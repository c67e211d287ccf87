#ifndef FACEWORK_CAPTURE_DETECTION_IO_H_
#define FACEWORK_CAPTURE_DETECTION_IO_H_

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "capture/bead_detector.h"
#include "core/atomic_file.h"

namespace facework {

// One camera's unlabelled bead detections, every frame: what model-based
// tracking (fitting/model_tracking.h) associates to the model's beads by
// proximity and colour.
//
// File format (.fdet, little-endian): the 8 bytes "FWDET\x01\0\0", the
// number of palette colours (uint32), then per frame in order: the frame
// index (int64, increasing), the number of detections (uint32), and per
// detection u, v [px] (float64), colour (int32), area [px], roundness and
// confidence (float32).
struct CameraDetections {
  int num_colours = 0;
  std::vector<int64_t> frames;                       // increasing
  std::vector<std::vector<BeadDetection>> detections;  // one list per entry of frames

  // The detections of a frame, or nullptr if the frame is not in the file.
  const std::vector<BeadDetection>* Find(int64_t frame) const;
};

// Streams frames to a .fdet file; nothing appears at the path until Close()
// (atomic: an exception or a cancelled job leaves no half file).
class DetectionWriter {
 public:
  DetectionWriter(const std::filesystem::path& path, int num_colours);
  // Frames must come in increasing order; colours must be in [0, num_colours).
  void Add(int64_t frame, const std::vector<BeadDetection>& detections);
  // When given, `correct_centre` rewrites every detection's centre first (in
  // place, one frame at a time: a correction known only once every frame is
  // seen, such as the sub-pixel phase correction, needs no copy in memory).
  void Close(const std::function<Eigen::Vector2d(const BeadDetection&)>& correct_centre = {});

 private:
  std::unique_ptr<AtomicFile> file_;
  std::ofstream out_;
  int num_colours_;
  int64_t last_frame_ = -1;
};

// A .fdet file read one frame at a time, from any thread: what model-based
// tracking of a long session reads instead of every detection in memory.
// Opening it checks the header and walks the frame records (their order and
// lengths); each Read checks its detections.
class DetectionFile {
 public:
  explicit DetectionFile(const std::filesystem::path& path);
  ~DetectionFile();
  DetectionFile(DetectionFile&& other) noexcept;
  DetectionFile(const DetectionFile&) = delete;
  DetectionFile& operator=(const DetectionFile&) = delete;
  DetectionFile& operator=(DetectionFile&&) = delete;

  int num_colours() const { return num_colours_; }
  const std::vector<int64_t>& frames() const { return frames_; }
  // The frame's detections into *out; false (and *out empty) when the file
  // does not have the frame. Errors as ReadDetections.
  bool Read(int64_t frame, std::vector<BeadDetection>* out) const;

 private:
  std::filesystem::path path_;
  int fd_ = -1;
  int num_colours_ = 0;
  std::vector<int64_t> frames_;    // increasing
  std::vector<uint64_t> offsets_;  // per frame, of its first detection
  std::vector<uint32_t> counts_;   // per frame
};

// Reads a .fdet file. Errors (facework::Error) name the file and the byte
// offset: a bad magic, a truncated record, frames out of order, a colour out
// of range, a coordinate that is not finite.
CameraDetections ReadDetections(const std::filesystem::path& path);
// The same on a file's bytes already in memory; messages name `path`.
CameraDetections ParseDetections(const std::string& bytes, const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_CAPTURE_DETECTION_IO_H_
