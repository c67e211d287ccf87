// libFuzzer target: the .fdet detection reader. It must answer with one
// detection list per frame, frames increasing and colours in range, or a
// facework::Error.
#include <string>

#include "capture/detection_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  CameraDetections d;
  try {
    d = ParseDetections(std::string(fuzz::Bytes(data, size)), "fuzz.fdet");
  } catch (const Error&) {
    return 0;
  }
  if (d.frames.size() != d.detections.size()) fuzz::Fail("frames and detection lists differ in number");
  for (size_t i = 1; i < d.frames.size(); ++i) {
    if (d.frames[i] <= d.frames[i - 1]) fuzz::Fail("frames out of order");
  }
  for (const auto& list : d.detections) {
    for (const BeadDetection& b : list) {
      if (b.colour < 0 || b.colour >= d.num_colours) fuzz::Fail("a colour out of range");
    }
  }
  return 0;
}
