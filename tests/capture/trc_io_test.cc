// TRC, marker CSV and the extension dispatch of marker files.
#include "capture/trc_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>
#include <vector>

#include "capture/marker_csv_io.h"
#include "capture/marker_io.h"
#include "core/atomic_file.h"
#include "core/error.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

fs::path TempDir() {
  const fs::path dir = fs::temp_directory_path() / ("facework_trc_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

// 4 markers x 30 frames at 120 Hz from file frame 11, with gaps, filled
// samples, unknown residuals and camera masks.
MarkerSet MakeSet() {
  MarkerSet set = MakeMarkerSet({"nose_tip", "lip.upper", "chin", "brow_l"}, TimeBase(120.0, 10 / 120.0), 30);
  set.first_frame = 11;
  set.descriptions = {"", "", "", ""};
  for (int64_t f = 0; f < 30; ++f) {
    for (int m = 0; m < 4; ++m) {
      const Eigen::Vector3d p(0.1 * m + 0.001 * f, -0.2 + 1e-4 * f * f, 1.0 / (3 + m + f));
      const int kind = static_cast<int>((f + 2 * m) % 6);
      if (kind == 0) {
        set.SetGap(f, m);
      } else if (kind == 1) {
        set.SetFilled(f, m, p);
      } else if (kind == 2) {
        set.SetMeasured(f, m, p, kNaN, 0);
      } else {
        set.SetMeasured(f, m, p, 1e-4 * (1 + f % 7), (1u << m) | (1u << (f % 9)), kind == 3 ? kNaN : 0.05 * f);
      }
    }
  }
  return set;
}

// Expects that reading `path` with `read` throws facework::Error whose message
// starts with "<path>:<line>:" and holds the fragment.
template <typename Reader>
void ExpectError(Reader read, const fs::path& path, const std::string& where, const std::string& fragment) {
  try {
    read(path);
    ADD_FAILURE() << "read " << path << " without an error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_EQ(message.rfind(path.string() + where, 0), 0u) << message;
    EXPECT_NE(message.find(fragment), std::string::npos) << "expected " << fragment << " in: " << message;
  }
}

TEST(TrcIo, RoundTrip) {
  const MarkerSet set = MakeSet();
  for (const auto& [units, write_filled] : {std::pair<const char*, bool>{"mm", true}, {"m", true}, {"mm", false}}) {
    SCOPED_TRACE(testing::Message() << units << (write_filled ? ", filled written" : ", filled left out"));
    const fs::path path = TempDir() / "round_trip.trc";
    TrcWriteOptions options;
    options.units = units;
    options.write_filled = write_filled;
    WriteTrc(set, path, options);
    const MarkerSet read = ReadTrc(path);
    EXPECT_EQ(read.labels, set.labels);
    EXPECT_EQ(read.first_frame, 11);
    EXPECT_EQ(read.positions.time_base(), set.positions.time_base());
    ASSERT_EQ(read.num_frames(), 30);
    for (int64_t f = 0; f < 30; ++f) {
      for (int m = 0; m < 4; ++m) {
        // By default a filled sample is a gap: never read back as measured.
        ASSERT_EQ(read.IsValid(f, m), set.IsValid(f, m) && (write_filled || !set.IsFilled(f, m)));
        if (!read.IsValid(f, m)) continue;
        // TRC cannot flag filled samples nor keep residuals and cameras.
        EXPECT_FALSE(read.IsFilled(f, m));
        EXPECT_TRUE(std::isnan(read.residual_m(f, m)));
        EXPECT_EQ(read.camera_mask(f, m), 0u);
        for (int a = 0; a < 3; ++a) {
          const double expected = set.Position(f, m)[a];
          if (std::string(units) == "m") {
            EXPECT_EQ(read.Position(f, m)[a], expected);
          } else {
            EXPECT_NEAR(read.Position(f, m)[a], expected, std::fabs(expected) * 4e-16);
          }
        }
      }
    }
    fs::remove_all(path.parent_path());
  }
}

TEST(TrcIo, ReadsOpenSimLayout) {
  // As OpenSim and Motion Analysis write it: CRLF, a blank line before the
  // data, trailing tabs, a gap as empty cells and one as NaN, units in m.
  const fs::path path = TempDir() / "opensim.trc";
  WriteFileAtomically(path,
                      "PathFileType\t4\t(X/Y/Z)\twalk.trc\r\n"
                      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\t"
                      "OrigNumFrames\r\n"
                      "60.00\t60.00\t3\t2\tm\t60.00\t1\t3\r\n"
                      "Frame#\tTime\tR.ASIS\t\t\tL.ASIS\t\t\t\r\n"
                      "\t\tX1\tY1\tZ1\tX2\tY2\tZ2\t\r\n"
                      "\r\n"
                      "1\t0.000\t1.5\t-0.25\t0.9\t1.4\t-0.25\t0.9\t\r\n"
                      "2\t0.01667\t\t\t\t1.41\t-0.25\t0.9\r\n"
                      "3\t0.03333\t1.52\t-0.25\t0.9\tNaN\tNaN\tNaN\r\n");
  const MarkerSet set = ReadTrc(path);
  EXPECT_EQ(set.labels, (std::vector<std::string>{"R.ASIS", "L.ASIS"}));
  EXPECT_EQ(set.positions.time_base().rate_hz(), 60.0);
  EXPECT_EQ(set.positions.time_base().offset_s(), 0.0);
  EXPECT_EQ(set.first_frame, 1);
  ASSERT_EQ(set.num_frames(), 3);
  EXPECT_EQ(set.Position(0, 0), Eigen::Vector3d(1.5, -0.25, 0.9));
  EXPECT_FALSE(set.IsValid(1, 0));
  EXPECT_EQ(set.Position(1, 1).x(), 1.41);
  EXPECT_TRUE(set.IsValid(2, 0));
  EXPECT_FALSE(set.IsValid(2, 1));
  fs::remove_all(path.parent_path());
}

TEST(TrcIo, InvalidInput) {
  const fs::path path = TempDir() / "bad.trc";
  const std::string head =
      "PathFileType\t4\t(X/Y/Z)\tbad.trc\n"
      "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames\n";
  const std::string names = "Frame#\tTime\ta\t\t\tb\t\t\n\t\tX1\tY1\tZ1\tX2\tY2\tZ2\n\n";
  const std::string good_values = "100\t100\t2\t2\tmm\t100\t1\t2\n";
  const auto expect = [&](const std::string& text, const std::string& where, const std::string& fragment) {
    WriteFileAtomically(path, text);
    ExpectError(ReadTrc, path, where, fragment);
  };
  WriteFileAtomically(path, head + good_values + names + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\n");
  EXPECT_EQ(ReadTrc(path).num_frames(), 2);

  expect("hello\n", ":1:", "PathFileType");
  expect(head + good_values + names + "1\t0\t1\t2\t3\t4\t5\n2\t0.01\t1\t2\t3\t4\t5\t6\n", ":7:", "expected 8 columns");
  expect(head + good_values + names + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5\t6\t7\n",
         ":8:", "expected 8 columns");
  expect(head + good_values + names + "1\t0\t1\t2\t3\t4\t5\t6\n2\t0.01\t1\t2\t3\t4\t5,5\t6\n",
         ":8:", "column 7 (Y of \"b\"): expected a number");
  expect(head + good_values + names + "1\t0\t1\t2\t3\t4\t5\t6\n4\t0.01\t1\t2\t3\t4\t5\t6\n",
         ":8:", "Frame# 4, expected 2");
  expect(head + good_values + names + "1\t0\t1\t2\t3\t4\t5\t6\n", ":3:", "NumFrames says 2");
  expect(head + "100\t100\t2\t3\tmm\t100\t1\t2\n" + names, ":4:", "NumMarkers (line 3) says 3");
  expect(head + "100\t100\t2\t2\tinch\t100\t1\t2\n" + names, ":3:", "Units");
  expect(head + "-5\t100\t2\t2\tmm\t100\t1\t2\n" + names, ":3:", "DataRate");
  expect(head + good_values + "Frame#\tTime\ta\t\tb\t\t\n\t\tX1\n\n", ":4:", "label \"b\" in column 5");
  expect(head + good_values + "Frame#\tTime\ta\t\t\ta\t\t\n\t\tX1\n\n1\t0\t1\t2\t3\t4\t5\t6\n2\t0\t1\t2\t3\t4\t5\t6\n",
         ":4:", "duplicate");
  fs::remove_all(path.parent_path());
}

TEST(MarkerCsvIo, RoundTrip) {
  const MarkerSet set = MakeSet();
  const fs::path path = TempDir() / "markers.csv";
  WriteMarkerCsv(set, path);
  const MarkerSet read = ReadMarkerCsv(path);
  EXPECT_EQ(read.labels, set.labels);
  EXPECT_EQ(read.first_frame, 11);
  // Everything survives exactly: flags, positions, residuals and
  // reprojection RMS (NaN too), masks.
  EXPECT_TRUE(read.positions == set.positions);
  EXPECT_EQ(read.camera_mask, set.camera_mask);
  for (int64_t f = 0; f < 30; ++f) {
    for (int m = 0; m < 4; ++m) {
      for (const auto& [a, e] : {std::pair<double, double>{read.residual_m(f, m), set.residual_m(f, m)},
                                 {read.reprojection_px(f, m), set.reprojection_px(f, m)}}) {
        EXPECT_TRUE(a == e || (std::isnan(a) && std::isnan(e))) << f << " " << m;
      }
    }
  }
  EXPECT_EQ(read.reprojection_px(4, 0), 0.2);
  // The file is a trajectory CSV: frame, then x, y, z, res, cams, rms_px per
  // marker.
  const std::string text = ReadFile(path);
  EXPECT_NE(text.find("time_s,frame,nose_tip.x,nose_tip.y,nose_tip.z,nose_tip.res,nose_tip.cams,nose_tip.rms_px,"
                      "lip.upper.x"),
            std::string::npos);

  // Positions only: residuals become unknown, the rest stays.
  MarkerCsvWriteOptions positions_only;
  positions_only.residuals_and_cameras = false;
  WriteMarkerCsv(set, path, positions_only);
  EXPECT_EQ(ReadFile(path).find(".res"), std::string::npos);
  const MarkerSet plain = ReadMarkerCsv(path);
  EXPECT_TRUE(plain.positions == set.positions);
  EXPECT_EQ(plain.first_frame, 11);
  EXPECT_TRUE(std::isnan(plain.residual_m(3, 0)));
  fs::remove_all(path.parent_path());
}

TEST(MarkerCsvIo, InvalidInput) {
  const fs::path path = TempDir() / "bad.csv";
  const std::string head = "# facework trajectory rate_hz=100 offset_s=0\n";
  const auto expect = [&](const std::string& text, const std::string& where, const std::string& fragment) {
    WriteFileAtomically(path, text);
    ExpectError(ReadMarkerCsv, path, where, fragment);
  };
  WriteFileAtomically(path, head + "time_s,a.x,a.y,a.z\n0,1,2,3\n0.01,,,\n");
  const MarkerSet ok = ReadMarkerCsv(path);
  EXPECT_EQ(ok.first_frame, 1);
  EXPECT_FALSE(ok.IsValid(1, 0));
  expect(head + "time_s,a.x,a.y,a.z,speed\n0,1,2,3,4\n", ":2:", "column \"speed\"");
  expect(head + "time_s,a.x,a.z\n0,1,3\n", ":2:", "missing the column \"a.y\"");
  expect(head + "time_s,a.x,a.y,a.z\n0,1,,3\n", ": frame 0 (line 3)", "x, y, z must be all empty");
  expect(head + "time_s,a.x,a.y,a.z\n0,1f,2,3f\n", ": frame 0", "all filled");
  expect(head + "time_s,a.x,a.y,a.z,a.res\n0,1,2,3,-1\n", ": frame 0", "residual >= 0");
  expect(head + "time_s,a.x,a.y,a.z,a.cams\n0,1,2,3,2.5\n", ": frame 0", "camera mask");
  expect(head + "time_s,frame,a.x,a.y,a.z\n0,5,1,2,3\n0.01,7,1,2,3\n", ": frame 1 (line 4)", "expected 6");
  expect(head + "time_s,a.x,a.y,a.z\n0,1,two,3\n", ":3:", "expected a finite number");
  const MarkerSet comma = MakeMarkerSet({"a,b"}, TimeBase(100.0), 1);
  EXPECT_THROW(WriteMarkerCsv(comma, path), Error);
  fs::remove_all(path.parent_path());
}

TEST(MarkerIo, DispatchOnExtension) {
  const MarkerSet set = MakeSet();
  const fs::path dir = TempDir();
  for (const char* name : {"m.c3d", "m.trc", "m.csv", "M.CSV", "m.C3D"}) {
    SCOPED_TRACE(name);
    WriteMarkers(set, dir / name);
    const MarkerSet read = ReadMarkers(dir / name);
    EXPECT_EQ(read.labels, set.labels);
    EXPECT_EQ(read.first_frame, 11);
    EXPECT_EQ(read.num_frames(), 30);
    // TRC leaves the filled samples out (TrcWriteOptions::write_filled).
    const bool trc = std::string(name) == "m.trc";
    for (int64_t f = 0; f < 30; ++f) {
      for (int m = 0; m < 4; ++m) EXPECT_EQ(read.IsValid(f, m), set.IsValid(f, m) && !(trc && set.IsFilled(f, m)));
    }
  }
  ExpectError(ReadMarkers, dir / "m.txt", ":", "expected .c3d, .trc or .csv");
  EXPECT_THROW(WriteMarkers(set, dir / "m.txt"), Error);
  EXPECT_FALSE(fs::exists(dir / "m.txt"));
  fs::remove_all(dir);
}

// The writers format the frames on several threads: the same bytes as on one,
// progress to the last frame, and no file when cancelled.
TEST(MarkerIo, SameBytesOnAnyThreadCount) {
  MarkerSet set = MakeMarkerSet({"a", "b", "c"}, TimeBase(100.0), 700);  // not a whole number of chunks
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < 3; ++m) {
      if ((f + m) % 11 == 0) continue;  // a gap
      const Eigen::Vector3d p(0.01 * m + 1e-5 * f, 0.02 * std::sin(0.01 * f), 0.5 + 1e-6 * f * m);
      if ((f + m) % 13 == 0) {
        set.SetFilled(f, m, p);
      } else {
        set.SetMeasured(f, m, p, 1e-4, 0b101u, 0.1);
      }
    }
  }
  const fs::path dir = TempDir();
  for (const char* name : {"t.c3d", "t.trc", "t.csv"}) {
    SCOPED_TRACE(name);
    WriteMarkers(set, dir / name, 1);
    const std::string one = ReadFile(dir / name);
    int64_t done = 0;
    JobControl job([&](const JobProgress& p) { done = p.done; });
    WriteMarkers(set, dir / name, 3, job);
    EXPECT_EQ(ReadFile(dir / name), one);
    EXPECT_EQ(done, set.num_frames());
    fs::remove(dir / name);
    JobControl cancelled;
    cancelled.RequestCancel();
    EXPECT_THROW(WriteMarkers(set, dir / name, 2, cancelled), Cancelled);
    EXPECT_FALSE(fs::exists(dir / name));
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace facework
