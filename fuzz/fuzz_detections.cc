// libFuzzer target: the .fdet detection readers. The whole-file reader must
// answer with one detection list per frame, frames increasing and colours in
// range, or a facework::Error; the frame-at-a-time reader (DetectionFile)
// must give the same frames and detections, or an error where it does.
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "capture/detection_io.h"
#include "core/atomic_file.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  const std::string bytes(fuzz::Bytes(data, size));
  bool whole_ok = true;
  CameraDetections d;
  try {
    d = ParseDetections(bytes, "fuzz.fdet");
  } catch (const Error&) {
    whole_ok = false;
  }
  if (whole_ok) {
    if (d.frames.size() != d.detections.size()) fuzz::Fail("frames and detection lists differ in number");
    for (size_t i = 1; i < d.frames.size(); ++i) {
      if (d.frames[i] <= d.frames[i - 1]) fuzz::Fail("frames out of order");
    }
    for (const auto& list : d.detections) {
      for (const BeadDetection& b : list) {
        if (b.colour < 0 || b.colour >= d.num_colours) fuzz::Fail("a colour out of range");
      }
    }
  }
  static const std::filesystem::path path =
      std::filesystem::temp_directory_path() / ("fuzz_detections_" + std::to_string(::getpid()) + ".fdet");
  WriteFileAtomically(path, bytes);
  bool frames_ok = true;
  try {
    const DetectionFile file(path);
    if (whole_ok && (file.frames() != d.frames || file.num_colours() != d.num_colours)) {
      fuzz::Fail("the two readers see different frames");
    }
    std::vector<BeadDetection> list;
    for (size_t i = 0; i < file.frames().size(); ++i) {
      if (!file.Read(file.frames()[i], &list)) fuzz::Fail("a listed frame does not read");
      if (!whole_ok) continue;
      if (list.size() != d.detections[i].size()) fuzz::Fail("the two readers see different detections");
      for (size_t k = 0; k < list.size(); ++k) {
        if (list[k].centre_px != d.detections[i][k].centre_px || list[k].colour != d.detections[i][k].colour) {
          fuzz::Fail("the two readers see different detections");
        }
      }
    }
  } catch (const Error&) {
    frames_ok = false;
  }
  if (frames_ok != whole_ok) fuzz::Fail("one reader fails where the other does not");
  return 0;
}
