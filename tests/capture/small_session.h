// A session without footage, for the tests and fuzz targets of readers that
// check names against a session: two 640x480 cameras at 50 fps (cam0,
// cam1) and three beads, b000 blue, b001 green, b002 blue.
#ifndef FACEWORK_TESTS_CAPTURE_SMALL_SESSION_H_
#define FACEWORK_TESTS_CAPTURE_SMALL_SESSION_H_

#include <string>
#include <utility>
#include <vector>

#include "capture/session.h"

namespace facework {

inline Session SmallSession() {
  Session s;
  for (const char* id : {"cam0", "cam1"}) {
    SessionCamera c;
    c.id = id;
    c.fps = 50;
    c.width = 640;
    c.height = 480;
    s.cameras.push_back(c);
  }
  s.palette = {{"blue", {0, 0, 255}}, {"green", {0, 255, 0}}};
  for (const auto& [id, colour] :
       std::vector<std::pair<std::string, std::string>>{{"b000", "blue"}, {"b001", "green"}, {"b002", "blue"}}) {
    BeadSpec b;
    b.id = id;
    b.colour = colour;
    s.beads.push_back(b);
  }
  return s;
}

}  // namespace facework

#endif  // FACEWORK_TESTS_CAPTURE_SMALL_SESSION_H_
