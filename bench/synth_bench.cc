// Times the virtual speaker against the targets of issue #3, in one process:
// the default session (4 cameras, 640x480, 100 fps, 2 utterances) must
// generate in under 60 s and the 240-utterance corpus in under 10 s on a
// 2-core machine. Each is also run on one thread, the baseline that shows
// what the parallel work buys (the outputs are identical, see the tests).
//   bench_synth [--out DIR] [--skip-single]
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <string>
#include <thread>

#include "core/parallel.h"
#include "samples/corpus_generator.h"
#include "bench/timing.h"
#include "samples/session_generator.h"

int main(int argc, char** argv) {
  namespace fs = std::filesystem;
  fs::path out = fs::temp_directory_path() / "facework_bench_synth";
  bool single = true;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--out" && i + 1 < argc) out = argv[++i];
    if (a == "--skip-single") single = false;
  }
  const int cores = facework::ResolveNumThreads(0);
  std::printf("bench_synth: %d hardware threads\n", cores);
  std::printf("%-44s %8s %8s %10s %8s\n", "what", "threads", "seconds", "target_s", "verdict");
  auto row = [](const char* what, int threads, double s, double target) {
    std::printf("%-44s %8d %8.2f %10.1f %8s\n", what, threads, s, target, target > 0 ? (s < target ? "pass" : "FAIL") : "-");
  };
  facework::SessionSynthSummary summary;
  for (const int threads : {cores, 1}) {
    if (threads == 1 && !single) break;
    facework::SessionSynthOptions options;
    options.threads = threads;
    fs::remove_all(out / "session");
    const double s = facework::SecondsOf([&] { summary = facework::GenerateSession(out / "session", options, facework::NullJob()); });
    row("default session (4 cams 640x480 100 fps)", threads, s, threads == cores ? 60.0 : 0.0);
  }
  std::printf("  (%d frames x %d cameras, %d beads, %.2f s of speech)\n", summary.num_frames, summary.num_cameras,
              summary.num_beads, summary.duration_s);
  facework::CorpusSummary corpus;
  for (const int threads : {cores, 1}) {
    if (threads == 1 && !single) break;
    facework::CorpusOptions options;
    options.threads = threads;
    fs::remove_all(out / "corpus");
    const double s = facework::SecondsOf([&] { corpus = facework::GenerateCorpus(out / "corpus", options, facework::NullJob()); });
    row("corpus of 240 utterances (with 3-D beads)", threads, s, threads == cores ? 10.0 : 0.0);
  }
  std::printf("  (%d utterances, %lld frames, %lld phones, %.1f s)\n", corpus.num_utterances,
              static_cast<long long>(corpus.num_frames), static_cast<long long>(corpus.num_phones), corpus.duration_s);
  fs::remove_all(out);
  return 0;
}
