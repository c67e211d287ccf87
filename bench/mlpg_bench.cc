// Compares our parameter generation (hmm/mlpg.h) and dynamic features
// (hmm/delta_windows.h) with SPTK 3.9's `mlpg` and `delta` (Debian package
// sptk), in one process, against the targets of issue #6:
//   (a) accuracy: on a realistic PDF sequence (state-wise constant means of a
//       smooth trajectory's features, variances spread over three decades),
//       ours vs `mlpg -s T-1`, SPTK's widest exact range: max relative
//       difference <= 1e-5;
//   (b) speed: 100 000 frames of 6 parameters with Δ and ΔΔ, ours vs
//       `mlpg -s 30` run as a user would (a process reading and writing
//       files): ratio >= 20;
//   (c) our ComputeDynamicFeatures vs `delta` with the same windows.
// Relative differences are max_t |ours - sptk| / max_t |sptk| per dimension,
// maximised over dimensions. Without SPTK the comparisons print
// "skipped: sptk not found" and the program still exits 0.
//   bench_mlpg [--frames N] [--repeats R]   (R runs of ours, 3 of SPTK; SPTK
//                                            tools: $FACEWORK_SPTK_BIN or
//                                            /usr/libexec/sptk/bin)
#include <fcntl.h>
#include <spawn.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "core/quantile.h"
#include "bench/timing.h"
#include "core/parallel.h"
#include "core/random.h"
#include "hmm/delta_windows.h"
#include "hmm/mlpg.h"

extern char** environ;

namespace facework {
namespace {

namespace fs = std::filesystem;

std::optional<fs::path> FindSptkTool(const std::string& name) {
  const char* dir = std::getenv("FACEWORK_SPTK_BIN");
  const fs::path path = fs::path(dir != nullptr ? dir : "/usr/libexec/sptk/bin") / name;
  if (::access(path.c_str(), X_OK) != 0) return std::nullopt;
  return path;
}

void WriteFloats(const fs::path& path, const FrameMatrix& m) {
  std::vector<float> values(static_cast<size_t>(m.size()));
  for (int64_t t = 0; t < m.rows(); ++t) {
    for (int64_t i = 0; i < m.cols(); ++i) values[t * m.cols() + i] = static_cast<float>(m(t, i));
  }
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(values.data()), static_cast<std::streamsize>(values.size() * sizeof(float)));
  if (!out) throw std::runtime_error("cannot write " + path.string());
}

FrameMatrix ReadFloats(const fs::path& path, int64_t cols) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const auto bytes = static_cast<int64_t>(in.tellg());
  in.seekg(0);
  std::vector<float> values(static_cast<size_t>(std::max<int64_t>(bytes, 0) / 4));
  in.read(reinterpret_cast<char*>(values.data()), static_cast<std::streamsize>(values.size() * sizeof(float)));
  FrameMatrix m(static_cast<int64_t>(values.size()) / cols, cols);
  for (int64_t t = 0; t < m.rows(); ++t) {
    for (int64_t i = 0; i < cols; ++i) m(t, i) = values[t * cols + i];
  }
  return m;
}

// Runs argv[0] with stdin from `in` and stdout to `out` (no shell) and
// returns the wall-clock seconds from spawn to exit.
double RunProcess(const std::vector<std::string>& argv, const fs::path& in, const fs::path& out) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_addopen(&actions, 0, in.c_str(), O_RDONLY, 0);
  posix_spawn_file_actions_addopen(&actions, 1, out.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  int status = 0;
  const double seconds = SecondsOf([&] {
    pid_t pid;
    if (posix_spawn(&pid, args[0], &actions, nullptr, args.data(), environ) != 0) {
      throw std::runtime_error("cannot run " + argv[0]);
    }
    waitpid(pid, &status, 0);
  });
  posix_spawn_file_actions_destroy(&actions);
  if (!WIFEXITED(status) || WEXITSTATUS(status) != 0) throw std::runtime_error(argv[0] + " failed");
  return seconds;
}

// A smooth trajectory of `dims` parameters (sums of slow sinusoids, 100 fps)
// and the PDF sequence an HMM would give for it: "states" of 2-9 frames whose
// means are the segment averages of the trajectory's static and dynamic
// features and whose variances are log-uniform over [1e-3, 1] times the
// feature's scale.
struct Input {
  FrameMatrix statics, means, variances;
};
Input MakeInput(int64_t num_frames, int64_t dims, const DeltaWindows& windows, uint64_t seed) {
  Rng rng(seed);
  Input input;
  input.statics.resize(num_frames, dims);
  for (int64_t d = 0; d < dims; ++d) {
    const double f1 = rng.Uniform(0.5, 3.0), f2 = rng.Uniform(3.0, 8.0), p1 = rng.Uniform(0, 6.3), p2 = rng.Uniform(0, 6.3);
    for (int64_t t = 0; t < num_frames; ++t) {
      const double s = t / 100.0;
      input.statics(t, d) = std::sin(6.283 * f1 * s + p1) + 0.3 * std::sin(6.283 * f2 * s + p2);
    }
  }
  const FrameMatrix features = ComputeDynamicFeatures(input.statics, windows);
  input.means.resize(num_frames, features.cols());
  input.variances.resize(num_frames, features.cols());
  for (int64_t t = 0; t < num_frames;) {
    const int64_t length = std::min<int64_t>(2 + static_cast<int64_t>(rng.UniformInt(8)), num_frames - t);
    const Eigen::RowVectorXd mean = features.middleRows(t, length).colwise().mean();
    for (int64_t i = 0; i < features.cols(); ++i) {
      const double scale = i < dims ? 1.0 : 0.01;
      const double variance = scale * std::pow(10.0, rng.Uniform(-3.0, 0.0));
      input.means.block(t, i, length, 1).setConstant(mean(i));
      input.variances.block(t, i, length, 1).setConstant(variance);
    }
    t += length;
  }
  // SPTK reads float32: give both the same rounded numbers.
  input.means = input.means.cast<float>().cast<double>();
  input.variances = input.variances.cast<float>().cast<double>();
  input.statics = input.statics.cast<float>().cast<double>();
  return input;
}

double MaxRelativeDifference(const FrameMatrix& ours, const FrameMatrix& reference) {
  if (ours.rows() != reference.rows() || ours.cols() != reference.cols()) return INFINITY;
  double worst = 0.0;
  for (int64_t d = 0; d < ours.cols(); ++d) {
    const double scale = std::max(reference.col(d).cwiseAbs().maxCoeff(), 1e-30);
    worst = std::max(worst, (ours.col(d) - reference.col(d)).cwiseAbs().maxCoeff() / scale);
  }
  return worst;
}

FrameMatrix PdfFileRows(const Input& input) {
  FrameMatrix rows(input.means.rows(), 2 * input.means.cols());
  rows << input.means, input.variances;  // per frame: all means, then all variances (mlpg -i 0)
  return rows;
}

void Row(const char* what, const std::string& figure, const std::string& target, const char* verdict) {
  std::printf("%-58s %14s %12s %8s\n", what, figure.c_str(), target.c_str(), verdict);
}
std::string Format(const char* format, double value) {
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

int Main(int argc, char** argv) {
  int64_t num_frames = 100000;
  int repeats = 11;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--frames" && i + 1 < argc) num_frames = std::atoll(argv[++i]);
    if (a == "--repeats" && i + 1 < argc) repeats = std::max(1, std::atoi(argv[++i]));
  }
  const int64_t dims = 6;
  const DeltaWindows windows;  // static, Δ = {-0.5, 0, 0.5}, ΔΔ = {1, -2, 1}
  const int cores = ResolveNumThreads(0);
  std::printf("bench_mlpg: %lld frames x %lld parameters, windows %s, %d hardware threads\n",
              static_cast<long long>(num_frames), static_cast<long long>(dims), windows.ToString().c_str(), cores);

  // Our timing needs no SPTK.
  const Input big = MakeInput(num_frames, dims, windows, 2024);
  MlpgOptions one_thread;
  MlpgOptions all_threads;
  all_threads.num_threads = 0;
  FrameMatrix ours_big;
  std::vector<double> ours_1, ours_n;
  // Two warm-up calls (first-touch page faults of a fresh heap), then the
  // median of `repeats` runs; the machine is shared, so medians, not minima.
  for (int r = 0; r < 2; ++r) GenerateParameters(big.means, big.variances, windows, one_thread);
  for (int r = 0; r < repeats; ++r) {
    ours_1.push_back(SecondsOf([&] { ours_big = GenerateParameters(big.means, big.variances, windows, one_thread); }));
    ours_n.push_back(SecondsOf([&] { GenerateParameters(big.means, big.variances, windows, all_threads); }));
  }
  const double ours_s = Quantile(ours_1, 0.5);

  const auto mlpg = FindSptkTool("mlpg");
  const auto delta = FindSptkTool("delta");
  std::printf("\n%-58s %14s %12s %8s\n", "what", "figure", "target", "verdict");
  Row("ours: GenerateParameters, 1 thread [ms, median]", Format("%.2f", 1e3 * ours_s), "-", "-");
  Row("ours: GenerateParameters, all threads [ms, median]", Format("%.2f", 1e3 * Quantile(ours_n, 0.5)), "-", "-");
  if (!mlpg || !delta) {
    std::printf("skipped: sptk not found (looked for mlpg and delta in %s; Debian package sptk)\n",
                std::getenv("FACEWORK_SPTK_BIN") != nullptr ? std::getenv("FACEWORK_SPTK_BIN") : "/usr/libexec/sptk/bin");
    return 0;
  }
  const fs::path dir = fs::temp_directory_path() / ("facework_bench_mlpg_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  const std::vector<std::string> window_args = {"-d", "-0.5", "0", "0.5", "-d", "1", "-2", "1"};
  auto mlpg_args = [&](int64_t range) {
    std::vector<std::string> args = {mlpg->string(), "-l", std::to_string(dims)};
    args.insert(args.end(), window_args.begin(), window_args.end());
    args.insert(args.end(), {"-s", std::to_string(range)});
    return args;
  };
  MlpgOptions sptk_edges;  // SPTK drops dynamic windows that leave the utterance
  sptk_edges.ignore_truncated_windows = true;

  // (a) Accuracy with SPTK's widest exact range, -s T - L (a larger -s
  // shifts SPTK's output by one frame: it flushes only min(T, s + L) frames).
  const int64_t small_frames = 400;
  const Input small = MakeInput(small_frames, dims, windows, 7);
  WriteFloats(dir / "small.pdf", PdfFileRows(small));
  RunProcess(mlpg_args(small_frames - windows.max_half_width()), dir / "small.pdf", dir / "small.c");
  const double exact_diff =
      MaxRelativeDifference(GenerateParameters(small.means, small.variances, windows, sptk_edges),
                            ReadFloats(dir / "small.c", dims));
  Row(Format("(a) max rel. diff vs SPTK mlpg -s %.0f (T = 400, exact)", small_frames - 1.0).c_str(),
      Format("%.2e", exact_diff), "<= 1e-05", exact_diff <= 1e-5 ? "pass" : "FAIL");

  // (b) Speed against the process a user runs, and SPTK's I/O alone: `mlpg
  // -l 18` without windows reads the same 36 floats per frame through the
  // same code and copies 18 out, so it costs process start + I/O.
  WriteFloats(dir / "big.pdf", PdfFileRows(big));
  std::vector<double> sptk_runs, io_runs;
  for (int r = 0; r < 3; ++r) {
    sptk_runs.push_back(RunProcess(mlpg_args(30), dir / "big.pdf", dir / "big.c"));
    io_runs.push_back(RunProcess({mlpg->string(), "-l", std::to_string(dims * windows.num_windows())},
                                 dir / "big.pdf", dir / "big.io"));
  }
  const double sptk_s = Quantile(sptk_runs, 0.5);
  const double io_s = Quantile(io_runs, 0.5);
  const FrameMatrix sptk_big = ReadFloats(dir / "big.c", dims);
  Row("SPTK mlpg -s 30 as a process, files in and out [ms, median]", Format("%.1f", 1e3 * sptk_s), "-", "-");
  Row("  of which process start + file I/O (mlpg -l 18, no windows)", Format("%.1f", 1e3 * io_s), "-", "-");
  Row("  so SPTK's computation alone [ms]", Format("%.1f", 1e3 * (sptk_s - io_s)), "-", "-");
  std::vector<double> ours_io;
  const int64_t width = dims * windows.num_windows();
  for (int r = 0; r < repeats; ++r) {
    ours_io.push_back(SecondsOf([&] {
      // As a user's program would: read the float file straight into the
      // means and variances, generate, write the float result.
      std::ifstream in(dir / "big.pdf", std::ios::binary);
      std::vector<float> frame(static_cast<size_t>(2 * width));
      FrameMatrix means(num_frames, width), variances(num_frames, width);
      for (int64_t t = 0; t < num_frames; ++t) {
        in.read(reinterpret_cast<char*>(frame.data()), static_cast<std::streamsize>(frame.size() * sizeof(float)));
        for (int64_t i = 0; i < width; ++i) {
          means(t, i) = frame[i];
          variances(t, i) = frame[width + i];
        }
      }
      WriteFloats(dir / "ours.c", GenerateParameters(means, variances, windows, one_thread));
    }));
  }
  Row("ours incl. reading and writing the same files, 1 thread [ms]", Format("%.1f", 1e3 * Quantile(ours_io, 0.5)), "-",
      "-");
  const double ratio = sptk_s / ours_s;
  Row("(b) speed-up: SPTK process / ours (1 thread)", Format("%.0fx", ratio), ">= 20x", ratio >= 20 ? "pass" : "FAIL");
  Row("    speed-up on computation alone (SPTK minus its I/O)", Format("%.0fx", (sptk_s - io_s) / ours_s), "-", "-");
  Row("    speed-up when ours also reads and writes the files", Format("%.0fx", sptk_s / Quantile(ours_io, 0.5)), "-",
      "-");
  const double s30_diff =
      MaxRelativeDifference(GenerateParameters(big.means, big.variances, windows, sptk_edges), sptk_big);
  Row("    max rel. diff of SPTK -s 30 vs exact (its truncation)", Format("%.2e", s30_diff), "-", "-");

  // (c) Dynamic features vs SPTK delta with the same windows (both replicate
  // the edge frames).
  WriteFloats(dir / "big.static", big.statics);
  std::vector<std::string> delta_args = {delta->string(), "-l", std::to_string(dims)};
  delta_args.insert(delta_args.end(), window_args.begin(), window_args.end());
  RunProcess(delta_args, dir / "big.static", dir / "big.delta");
  const double delta_diff = MaxRelativeDifference(ComputeDynamicFeatures(big.statics, windows),
                                                  ReadFloats(dir / "big.delta", dims * windows.num_windows()));
  Row("(c) max rel. diff ComputeDynamicFeatures vs SPTK delta", Format("%.2e", delta_diff), "<= 1e-06",
      delta_diff <= 1e-6 ? "pass" : "FAIL");
  fs::remove_all(dir);
  return 0;
}

}  // namespace
}  // namespace facework

int main(int argc, char** argv) {
  try {
    return facework::Main(argc, argv);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "bench_mlpg: %s\n", e.what());
    return 1;
  }
}
