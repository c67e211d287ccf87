#include "core/trajectory.h"

#include <filesystem>
#include <fstream>

#include <unistd.h>

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/trajectory_io.h"
#include "tests/temp_path.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

Trajectory Sample() {
  Trajectory t(TimeBase(100.0, 1.5), {"jaw_open", "lip_rounding", "b001.x"}, 5);
  for (int64_t f = 0; f < 5; ++f) {
    for (int c = 0; c < 3; ++c) t.Set(f, c, 0.1 * f + c + 1.0 / 3.0);
  }
  t.SetInvalid(2, 1);
  t.SetFilled(3, 2, -7.25e-9);
  return t;
}

fs::path TempDir() {
  const fs::path dir = TempPath("traj");
  fs::create_directories(dir);
  return dir;
}

TEST(Trajectory, Nominal) {
  const Trajectory t = Sample();
  EXPECT_EQ(t.num_frames(), 5);
  EXPECT_EQ(t.num_channels(), 3);
  EXPECT_EQ(t.ChannelIndex("lip_rounding"), 1);
  EXPECT_FALSE(t.FindChannel("nope"));
  EXPECT_FALSE(t.IsValid(2, 1));
  EXPECT_TRUE(std::isnan(t.value(2, 1)));
  EXPECT_TRUE(t.IsFilled(3, 2));
  EXPECT_FALSE(t.IsFilled(3, 1));
  EXPECT_FALSE(t.FrameValid(2));
  EXPECT_TRUE(t.FrameValid(1));
  EXPECT_EQ(t.CountValid(), 14);
  t.Check();
}

TEST(Trajectory, NonFiniteBecomesInvalid) {
  Trajectory t(TimeBase(), {"a"}, 2);
  t.Set(0, 0, std::numeric_limits<double>::infinity());
  t.Set(1, 0, std::nan(""));
  EXPECT_EQ(t.CountValid(), 0);
  t.Check();
}

TEST(Trajectory, Slice) {
  const Trajectory t = Sample();
  const Trajectory s = t.Slice(2, 4);
  EXPECT_EQ(s.num_frames(), 2);
  EXPECT_DOUBLE_EQ(s.time_base().SecondsAt(0), t.time_base().SecondsAt(2));
  EXPECT_FALSE(s.IsValid(0, 1));
  EXPECT_TRUE(s.IsFilled(1, 2));
  EXPECT_THROW(t.Slice(3, 9), InternalError);
}

TEST(Trajectory, InvalidInput) {
  EXPECT_THROW(Trajectory(TimeBase(), {"a", "a"}, 3), Error);
  EXPECT_THROW(Trajectory(TimeBase(), {""}, 3), Error);
  EXPECT_THROW(Trajectory(TimeBase(), {"a"}, -1), Error);
  EXPECT_THROW(Sample().ChannelIndex("missing"), Error);
}

TEST(TrajectoryIo, CsvRoundTrip) {
  const fs::path path = TempDir() / "t.csv";
  const Trajectory t = Sample();
  WriteTrajectoryCsv(t, path);
  EXPECT_TRUE(ReadTrajectory(path) == t);
}

TEST(TrajectoryIo, BinaryRoundTrip) {
  const fs::path path = TempDir() / "t.ftraj";
  const Trajectory t = Sample();
  WriteTrajectoryBinary(t, path);
  EXPECT_TRUE(ReadTrajectory(path) == t);
  // float32 keeps the mask and rounds the values.
  WriteTrajectoryBinary(t, path, ValuePrecision::kFloat32);
  const Trajectory f = ReadTrajectoryBinary(path);
  EXPECT_EQ(f.flag_matrix(), t.flag_matrix());
  EXPECT_NEAR(f.value(4, 2), t.value(4, 2), 1e-6);
  EXPECT_FALSE(f == t);
}

TEST(TrajectoryIo, CorruptBinary) {
  const fs::path path = TempDir() / "bad.ftraj";
  WriteTrajectoryBinary(Sample(), path);
  const std::string good = ReadFile(path);
  // Truncated anywhere: a clear error naming the file, never a crash.
  for (size_t n = 0; n < good.size(); n += 7) {
    WriteFileAtomically(path, good.substr(0, n));
    try {
      ReadTrajectoryBinary(path);
      FAIL() << "truncated at " << n << " was accepted";
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(path.string()), std::string::npos) << e.what();
    }
  }
  std::string bad_magic = good;
  bad_magic[0] = 'X';
  WriteFileAtomically(path, bad_magic);
  EXPECT_THROW(ReadTrajectoryBinary(path), Error);
}

TEST(TrajectoryIo, MalformedCsv) {
  const fs::path path = TempDir() / "bad.csv";
  const auto expect_error = [&](const std::string& text, const std::string& fragment) {
    WriteFileAtomically(path, text);
    try {
      ReadTrajectoryCsv(path);
      FAIL() << "accepted: " << text;
    } catch (const Error& e) {
      EXPECT_NE(std::string(e.what()).find(fragment), std::string::npos) << e.what();
    }
  };
  expect_error("time_s,a\n0,1\n", ":1:");
  expect_error("# facework trajectory rate_hz=100 offset_s=0\nt,a\n", ":2:");
  expect_error("# facework trajectory rate_hz=100 offset_s=0\ntime_s,a\n0,1,2\n", ":3: expected 2 fields");
  expect_error("# facework trajectory rate_hz=100 offset_s=0\ntime_s,a\n0,1\n0.01,abc\n", ":4: column \"a\"");
  expect_error("# facework trajectory rate_hz=0 offset_s=0\ntime_s,a\n", "rate");
}

TEST(AtomicFile, NothingLeftOnFailure) {
  const fs::path dir = TempDir() / "atomic";
  fs::remove_all(dir);
  WriteFileAtomically(dir / "keep.txt", "old");
  {
    AtomicFile file(dir / "keep.txt");
    std::ofstream(file.temp_path()) << "half a fi";
    // Destroyed without Commit(): as if an exception had been thrown.
  }
  EXPECT_EQ(ReadFile(dir / "keep.txt"), "old");
  size_t files = 0;
  for (const auto& entry : fs::directory_iterator(dir)) files += entry.is_regular_file();
  EXPECT_EQ(files, 1u);
  WriteFileAtomically(dir / "keep.txt", "new");
  EXPECT_EQ(ReadFile(dir / "keep.txt"), "new");
  EXPECT_THROW(ReadFile(dir / "missing.txt"), Error);
}

}  // namespace
}  // namespace facework
