#include "cli/command.h"

#include <cstdio>

#include <iostream>

namespace facework {

void AddCommonOptions(CLI::App* step, CommonOptions* options, bool reads_session) {
  if (reads_session) {
    step->add_option("--session", options->session, "Session folder (holding session.json)")->required();
    step->add_option("--out", options->out, "Output folder (default: <session>/derived)");
  }
  step->add_option("--threads", options->threads, "Worker threads (0: all cores)")->check(CLI::Range(0, 1024));
  step->add_flag("--quiet,-q", options->quiet, "No progress bar and no summary");
  step->add_flag("--verbose,-v", options->verbose, "More detail");
}

void Say(const CommonOptions& options, const std::string& line) {
  if (!options.quiet) std::cout << line << "\n";
}

std::string Fixed(double x, int digits) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, x);
  return buffer;
}

}  // namespace facework
