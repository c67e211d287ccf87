#include "hmm/hmm_binary_io.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>

#include "core/atomic_file.h"
#include "hmm/htk_mmf_io.h"
#include "tests/hmm/random_set.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

namespace fs = std::filesystem;

TEST(HmmBinary, RoundTripIsExact) {
  const HmmModelSet set = RandomSet(5);
  const fs::path path = TestDir("hmm_binary") / "models.fwhmm";
  WriteHmmModelSetBinary(set, path);
  const HmmModelSet read = ReadHmmModelSetBinary(path);
  EXPECT_EQ(read, set);
  EXPECT_EQ(read.state_names, set.state_names);
  EXPECT_EQ(read.transition_names, set.transition_names);
  EXPECT_EQ(read.models[4].state_ids[1], read.models[3].state_ids[1]);  // the tie survives
  // The same set through the text MMF agrees too (the MMF keeps 17 digits).
  WriteHtkMmf(read, path.parent_path() / "cmp.mmf");
  HmmModelSet no_durations = set;
  for (HmmModelSet::Model& m : no_durations.models) m.durations.clear();
  EXPECT_EQ(ReadHtkMmf(path.parent_path() / "cmp.mmf"), no_durations);
}

TEST(HmmBinary, SetWithoutNamesOrDurations) {
  HmmModelSet set = RandomSet(6);
  set.state_names.clear();
  set.transition_names.clear();
  for (HmmModelSet::Model& m : set.models) m.durations.clear();
  const fs::path path = TestDir("hmm_binary") / "plain.fwhmm";
  WriteHmmModelSetBinary(set, path);
  const HmmModelSet read = ReadHmmModelSetBinary(path);
  EXPECT_EQ(read, set);
  EXPECT_TRUE(read.state_names.empty());
  EXPECT_TRUE(read.models[0].durations.empty());
}

// Every prefix of a valid file is refused with the file's name and a byte
// offset, never read as a smaller set.
TEST(HmmBinary, EveryTruncationIsAnError) {
  const std::string bytes = FormatHmmModelSetBinary(RandomSet(7));
  EXPECT_EQ(ParseHmmModelSetBinary(bytes, "whole.fwhmm"), RandomSet(7));
  for (size_t n = 0; n < bytes.size(); ++n) {
    const std::string message = ErrorMessage([&] { ParseHmmModelSetBinary(bytes.substr(0, n), "cut.fwhmm"); });
    EXPECT_EQ(message.rfind("cut.fwhmm: byte ", 0), 0u) << n << ": " << message;
  }
}

TEST(HmmBinary, MalformedFiles) {
  const fs::path dir = TestDir("hmm_binary");
  const HmmModelSet set = RandomSet(8);
  WriteHmmModelSetBinary(set, dir / "good.fwhmm");
  const std::string good = ReadFile(dir / "good.fwhmm");
  const fs::path bad = dir / "bad.fwhmm";
  const auto read_patched = [&](size_t at, const std::string& patch) {
    std::string b = good;
    b.replace(at, patch.size(), patch);
    WriteFileAtomically(bad, b);
    return ErrorMessage([&] { ReadHmmModelSetBinary(bad); });
  };
  EXPECT_NE(read_patched(0, "FWTRAJ").find("not a facework model set"), std::string::npos);
  EXPECT_NE(read_patched(8, std::string("\x02\0\0\0", 4)).find("byte 8: unsupported version 2"), std::string::npos);
  WriteFileAtomically(bad, good + "x");
  EXPECT_ERROR_CONTAINS(ReadHmmModelSetBinary(bad), "1 bytes after the last model");
  // The first state's first variance (after magic, version, vector size,
  // two stream widths, the kind, the state count and an empty name).
  const size_t variance0 = 8 + 4 + 4 + 4 + 2 * 4 + 2 + 4 + 4 + 8 * set.vector_size;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(read_patched(variance0, std::string(reinterpret_cast<const char*>(&nan), 8)).find("variance 0"),
            std::string::npos);
  // A state count far beyond the file.
  EXPECT_NE(read_patched(8 + 4 + 4 + 4 + 2 * 4 + 2, std::string("\xff\xff\xff\x0f", 4)).find("cannot fit"),
            std::string::npos);
  EXPECT_ERROR_CONTAINS(ReadHmmModelSetBinary(dir / "missing.fwhmm"), "missing.fwhmm");
  // A set the checks refuse is not written.
  HmmModelSet broken = set;
  broken.models[1].state_ids[0] = 999;
  EXPECT_THROW(WriteHmmModelSetBinary(broken, dir / "broken.fwhmm"), Error);
  EXPECT_FALSE(fs::exists(dir / "broken.fwhmm"));
}

}  // namespace
}  // namespace facework
