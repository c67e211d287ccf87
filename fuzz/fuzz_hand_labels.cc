// libFuzzer target: the hand-labels CSV reader on arbitrary text, against a
// small session (tests/capture/small_session.h), then the snap of its
// clicks to a few detections. It must answer with labels that name a
// session camera and bead, a finite pixel inside the image, each (camera,
// bead) once, or with a facework::Error.
#include <cmath>
#include <set>
#include <tuple>
#include <utility>

#include "capture/hand_labels.h"
#include "fuzz/fuzz_common.h"
#include "tests/capture/small_session.h"

namespace {

facework::BeadDetection At(double u, double v, int colour) {
  facework::BeadDetection d;
  d.centre_px = Eigen::Vector2d(u, v);
  d.colour = colour;
  return d;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  static const Session session = SmallSession();
  HandLabels labels;
  try {
    labels = ParseHandLabels(fuzz::Bytes(data, size), "fuzz.csv", session);
  } catch (const Error&) {
    return 0;
  }
  if (labels.labels.empty()) fuzz::Fail("no labels without an error");
  std::set<std::tuple<int64_t, int, int>> seen;
  for (const HandLabel& l : labels.labels) {
    if (l.camera < 0 || l.camera >= 2 || l.bead < 0 || l.bead >= 3) fuzz::Fail("a camera or bead out of range");
    if (!l.pixel.allFinite() || l.pixel.x() < -0.5 || l.pixel.x() > 639.5 || l.pixel.y() < -0.5 ||
        l.pixel.y() > 479.5) {
      fuzz::Fail("a pixel outside the image");
    }
    if (l.frame < 0) fuzz::Fail("a negative frame without an error");
    if (l.line < 1 || !seen.insert({l.frame, l.camera, l.bead}).second) {
      fuzz::Fail("a bad line, or a bead labelled twice in a frame");
    }
  }
  const std::vector<std::vector<BeadDetection>> found = {{At(10, 10, 0), At(12, 10, 1), At(320, 240, 0)},
                                                         {At(10, 10, 0), At(600, 400, 0)}};
  try {
    const std::vector<std::vector<int>> snapped = SnapHandLabels(labels, labels.Frames().front(), session, found, 4.0);
    for (size_t c = 0; c < snapped.size(); ++c) {
      std::set<int> taken;
      for (const int d : snapped[c]) {
        if (d >= static_cast<int>(found[c].size()) || (d >= 0 && !taken.insert(d).second)) {
          fuzz::Fail("a snap out of range or onto a taken detection");
        }
      }
    }
  } catch (const Error&) {
  }
  return 0;
}
