// facework: facial motion capture and gestural segmentation, one subcommand
// per pipeline step. Exit status: 0 on success, 1 on a user error (one line
// on stderr naming the file, the place and what was expected), 2 on an
// internal error.
#include <exception>
#include <iostream>

#include <CLI/CLI.hpp>

#include "cli/command.h"
#include "core/error.h"
#include "core/version.h"

int main(int argc, char** argv) {
  CLI::App app{
      "facework: a workbench for facial motion capture and gestural segmentation.\n"
      "Steps run on a session folder (see docs/session-format.md); `facework <step> --help`\n"
      "describes each."};
  app.name("facework");
  app.set_version_flag("--version", std::string("facework ") + facework::kVersion);
  app.require_subcommand(1);
  app.failure_message([](const CLI::App*, const CLI::Error& e) {
    return std::string("facework: error: ") + e.what() + " (see --help)\n";
  });
  facework::AddSynthCommands(&app);
  facework::AddCheckCommand(&app);
  facework::AddCalibrateCommand(&app);
  facework::AddCaptureCommands(&app);
  facework::AddFittingCommands(&app);
  facework::AddRunCommand(&app);
  facework::AddLabelsCommands(&app);
  facework::AddExportCommands(&app);
  facework::AddHmmCommands(&app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    const int code = app.exit(e);
    return code == 0 ? 0 : 1;
  } catch (const facework::Error& e) {
    std::cerr << "facework: error: " << e.what() << "\n";
    return 1;
  } catch (const facework::Cancelled&) {
    std::cerr << "facework: cancelled\n";
    return 1;
  } catch (const std::exception& e) {
    std::cerr << "facework: internal error: " << e.what() << "\n";
    return 2;
  }
  return 0;
}
