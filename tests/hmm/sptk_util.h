// Helpers for the tests that compare facework::hmm with SPTK 3.9's command
// line tools (Debian package sptk): where the tools are, and their raw
// float32 files (native byte order, one frame after another).
#ifndef FACEWORK_TESTS_HMM_SPTK_UTIL_H_
#define FACEWORK_TESTS_HMM_SPTK_UTIL_H_

#include <unistd.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <vector>

#include "core/error.h"
#include "core/strings.h"
#include "hmm/delta_windows.h"

namespace facework {

// The SPTK tool `name`: $FACEWORK_SPTK_BIN/name if that variable is set,
// otherwise Debian's /usr/libexec/sptk/bin/name; nullopt if not executable.
inline std::optional<std::filesystem::path> FindSptkTool(const std::string& name) {
  const char* dir = std::getenv("FACEWORK_SPTK_BIN");
  const std::filesystem::path path = std::filesystem::path(dir != nullptr ? dir : "/usr/libexec/sptk/bin") / name;
  if (::access(path.c_str(), X_OK) != 0) return std::nullopt;
  return path;
}

// Writes the rows of m as float32, native order (SPTK's default "f" format).
inline void WriteFloats(const std::filesystem::path& path, const FrameMatrix& m) {
  std::vector<float> values(static_cast<size_t>(m.size()));
  for (int64_t t = 0; t < m.rows(); ++t) {
    for (int64_t i = 0; i < m.cols(); ++i) values[t * m.cols() + i] = static_cast<float>(m(t, i));
  }
  std::ofstream out(path, std::ios::binary);
  out.write(reinterpret_cast<const char*>(values.data()), static_cast<std::streamsize>(values.size() * sizeof(float)));
  if (!out) throw Error(StrCat(path.string(), ": cannot write"));
}

// Reads float32 values into rows of `cols` values.
inline FrameMatrix ReadFloats(const std::filesystem::path& path, int64_t cols) {
  std::ifstream in(path, std::ios::binary | std::ios::ate);
  const auto bytes = static_cast<int64_t>(in.tellg());
  in.seekg(0);
  std::vector<float> values(static_cast<size_t>(bytes / sizeof(float)));
  in.read(reinterpret_cast<char*>(values.data()), static_cast<std::streamsize>(values.size() * sizeof(float)));
  FrameMatrix m(static_cast<int64_t>(values.size()) / cols, cols);
  for (int64_t t = 0; t < m.rows(); ++t) {
    for (int64_t i = 0; i < cols; ++i) m(t, i) = values[t * cols + i];
  }
  return m;
}

// Rounds every value to float32, as the files given to SPTK do.
inline FrameMatrix RoundToFloat(const FrameMatrix& m) { return m.cast<float>().cast<double>(); }

}  // namespace facework

#endif  // FACEWORK_TESTS_HMM_SPTK_UTIL_H_
