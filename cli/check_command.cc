// facework check: validate a session and summarise it.
#include <memory>

#include "capture/session.h"
#include "cli/command.h"
#include "core/strings.h"

namespace facework {

void RunCheck(const CommonOptions& options) {
  const Session session = LoadSession(options.session);
  int rigid = 0;
  for (const BeadSpec& b : session.beads) rigid += b.rigid;
  Say(options, StrCat("check: ", session.directory.string(), ": ", session.cameras.size(), " cameras, ",
                      session.calibration.footage.size(), " with board footage, ", session.utterances.size(),
                      " utterances, ", session.beads.size(), " beads (", rigid, " rigid), audio: ",
                      session.audio ? *session.audio : "none"));
  if (options.verbose) {
    for (const SessionCamera& c : session.cameras) {
      Say(options, StrCat("  camera ", c.id, ": ", c.width, "x", c.height, " at ", c.fps, " fps, ", c.footage.path));
    }
    for (const Utterance& u : session.utterances) {
      Say(options, StrCat("  utterance ", u.id, ": ", u.start_s, "-", u.end_s, " s, ", u.labels));
    }
  }
}

void AddCheckCommand(CLI::App* app) {
  auto options = std::make_shared<CommonOptions>();
  CLI::App* check = app->add_subcommand("check", "Validate a session folder and summarise it");
  AddCommonOptions(check, options.get(), true);
  check->callback([options]() { RunCheck(*options); });
}

}  // namespace facework
