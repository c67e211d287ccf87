#include "cli/progress_bar.h"

#include <unistd.h>

#include <cmath>

#include "core/strings.h"

namespace facework {
namespace {

std::string Clock(double seconds) {
  const auto s = static_cast<long>(std::lround(std::max(0.0, seconds)));
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%ld:%02ld", s / 60, s % 60);
  return buffer;
}

}  // namespace

bool StderrIsTerminal() { return ::isatty(STDERR_FILENO) == 1; }

ProgressBar::ProgressBar(bool enabled) : enabled_(enabled) {}

ProgressBar::~ProgressBar() { Finish(); }

JobControl::Callback ProgressBar::Callback() {
  return [this](const JobProgress& progress) { Update(progress); };
}

std::string ProgressBar::Format(const JobProgress& p, double elapsed_s, int width) {
  std::string line = p.stage;
  if (p.total > 0) {
    const double fraction = std::min(1.0, static_cast<double>(p.done) / static_cast<double>(p.total));
    const int filled = static_cast<int>(fraction * width);
    line += " [" + std::string(filled, '#') + std::string(width - filled, '.') + "] ";
    line += StrCat(p.done, "/", p.total);
  } else {
    line += StrCat(" ", p.done);
  }
  if (elapsed_s > 0 && p.done > 0) {
    const double rate = p.done / elapsed_s;
    char buffer[32];
    std::snprintf(buffer, sizeof(buffer), "  %.1f/s", rate);
    line += buffer;
    if (p.total > 0) line += "  ETA " + Clock((p.total - p.done) / rate);
  }
  return line;
}

void ProgressBar::Update(const JobProgress& progress) {
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  if (progress.stage != stage_) {
    if (drawn_) Finish();
    stage_ = progress.stage;
    stage_start_ = now;
  }
  const double elapsed = std::chrono::duration<double>(now - stage_start_).count();
  const bool last = progress.total > 0 && progress.done >= progress.total;
  if (elapsed < 0.5 && !(last && drawn_)) return;
  if (!last && drawn_ && now - last_draw_ < std::chrono::milliseconds(100)) return;
  last_draw_ = now;
  std::fprintf(stderr, "\r%s\033[K", Format(progress, elapsed, 30).c_str());
  std::fflush(stderr);
  drawn_ = true;
}

void ProgressBar::Finish() {
  if (drawn_) {
    std::fprintf(stderr, "\n");
    drawn_ = false;
  }
}

}  // namespace facework
