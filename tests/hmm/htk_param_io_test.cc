#include "hmm/htk_param_io.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <limits>
#include <string>
#include <utility>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/random.h"
#include "tests/hmm/test_util.h"

namespace facework {
namespace {

// A USER_D_A file of 2 frames x 3 values at 100 frames/s, written byte by
// byte: nSamples = 2, sampPeriod = 100000 = 0x000186A0, sampSize = 12,
// parmKind = 9 | 0400 | 01000 = 0x0309; then big-endian float32
// 1.0 = 3F800000, -2.0 = C0000000, 0.5 = 3F000000, 0.0, 100.0 = 42C80000,
// -0.25 = BE800000.
std::string HandWrittenFixture() {
  const unsigned char bytes[] = {
      0x00, 0x00, 0x00, 0x02, 0x00, 0x01, 0x86, 0xA0, 0x00, 0x0C, 0x03, 0x09,  // header
      0x3F, 0x80, 0x00, 0x00, 0xC0, 0x00, 0x00, 0x00, 0x3F, 0x00, 0x00, 0x00,  // frame 0
      0x00, 0x00, 0x00, 0x00, 0x42, 0xC8, 0x00, 0x00, 0xBE, 0x80, 0x00, 0x00,  // frame 1
  };
  return std::string(reinterpret_cast<const char*>(bytes), sizeof(bytes));
}

HtkParameters FixtureParameters() {
  HtkParameters p;
  p.sample_period_100ns = 100000;
  p.parm_kind = kHtkUser | kHtkQualD | kHtkQualA;
  p.samples.resize(2, 3);
  p.samples << 1.0, -2.0, 0.5, 0.0, 100.0, -0.25;
  return p;
}

TEST(HtkParameters, ReadsHandWrittenBigEndianFixture) {
  const HtkParameters p = ParseHtkParameters(HandWrittenFixture(), "fixture.htk");
  EXPECT_EQ(p.sample_period_100ns, 100000);
  EXPECT_EQ(p.parm_kind, 0x0309);
  EXPECT_EQ(FormatHtkParmKind(p.parm_kind), "USER_D_A");
  EXPECT_EQ(p.samples, FixtureParameters().samples);
}

TEST(HtkParameters, WritesTheSameBytes) {
  EXPECT_EQ(FormatHtkParameters(FixtureParameters()), HandWrittenFixture());
}

TEST(HtkParameters, RoundTrip) {
  const auto dir = TestDir("hmm");
  Rng rng(17);
  HtkParameters p;
  p.sample_period_100ns = 166667;  // 60 frames/s
  p.parm_kind = ParseHtkParmKind("USER_D_A_Z");
  p.samples.resize(123, 18);
  for (int64_t t = 0; t < p.samples.rows(); ++t) {
    for (int64_t i = 0; i < p.samples.cols(); ++i) p.samples(t, i) = static_cast<float>(rng.Normal(0.0, 10.0));
  }
  WriteHtkParameters(p, dir / "x.htk");
  EXPECT_EQ(std::filesystem::file_size(dir / "x.htk"), 12u + 123u * 18u * 4u);
  const HtkParameters q = ReadHtkParameters(dir / "x.htk");
  EXPECT_EQ(q.sample_period_100ns, p.sample_period_100ns);
  EXPECT_EQ(q.parm_kind, p.parm_kind);
  EXPECT_EQ(q.samples, p.samples);  // float32-representable values survive exactly
  // Values rounded to float32 on write.
  p.samples(0, 0) = 0.1;
  WriteHtkParameters(p, dir / "y.htk");
  EXPECT_EQ(ReadHtkParameters(dir / "y.htk").samples(0, 0), static_cast<double>(0.1f));
}

TEST(HtkParameters, Empty) {
  HtkParameters p;
  p.samples.resize(0, 4);
  const HtkParameters q = ParseHtkParameters(FormatHtkParameters(p), "empty.htk");
  EXPECT_EQ(q.samples.rows(), 0);
  EXPECT_EQ(q.samples.cols(), 4);
}

TEST(HtkParameters, ParmKindNames) {
  EXPECT_EQ(ParseHtkParmKind("USER"), kHtkUser);
  EXPECT_EQ(ParseHtkParmKind("MFCC_E_D_A"), 6 | kHtkQualE | kHtkQualD | kHtkQualA);
  EXPECT_EQ(ParseHtkParmKind("MFCC_0_D_A_Z"), 6 | kHtkQual0 | kHtkQualD | kHtkQualA | kHtkQualZ);
  for (const char* name : {"USER_D_A", "PLP_E_N_D_A", "MFCC_D_A_0", "FBANK_Z_K", "ANON"}) {
    EXPECT_EQ(FormatHtkParmKind(ParseHtkParmKind(name)), name);
  }
  EXPECT_ERROR_CONTAINS(ParseHtkParmKind("USR_D"), "unknown base kind \"USR\"");
  EXPECT_ERROR_CONTAINS(ParseHtkParmKind("USER_Q"), "unknown qualifier \"_Q\"");
}

TEST(HtkParameters, CrcQualifierIsSkipped) {
  std::string bytes = HandWrittenFixture();
  bytes[10] = static_cast<char>(0x13);  // | _K (010000 = 0x1000)
  bytes += std::string("\x12\x34", 2);
  const HtkParameters p = ParseHtkParameters(bytes, "crc.htk");
  EXPECT_EQ(FormatHtkParmKind(p.parm_kind), "USER_D_A_K");
  EXPECT_EQ(p.samples, FixtureParameters().samples);
  EXPECT_ERROR_CONTAINS(FormatHtkParameters(p), "cannot write kind USER_D_A_K");
}

TEST(HtkParameters, InvalidInput) {
  const std::string good = HandWrittenFixture();
  EXPECT_ERROR_CONTAINS(ParseHtkParameters(good.substr(0, 7), "a.htk"),
                        "a.htk: truncated HTK parameter file: expected a 12-byte header, got 7 bytes");
  EXPECT_ERROR_CONTAINS(ParseHtkParameters(good.substr(0, 30), "a.htk"),
                        "a.htk: truncated HTK parameter file: header says 2 frames of 12 bytes (36 bytes in all), "
                        "got 30 bytes");
  EXPECT_ERROR_CONTAINS(ParseHtkParameters(good + "x", "a.htk"), "a.htk: oversized HTK parameter file");
  {
    std::string compressed = good;
    compressed[10] = static_cast<char>(0x07);  // | _C (02000 = 0x0400)
    EXPECT_ERROR_CONTAINS(ParseHtkParameters(compressed, "c.htk"),
                          "c.htk: compressed HTK parameter files (USER_D_A_C, qualifier _C) are not supported");
  }
  {
    std::string waveform = good;
    waveform[11] = 0x00;
    waveform[10] = 0x00;
    EXPECT_ERROR_CONTAINS(ParseHtkParameters(waveform, "w.htk"), "WAVEFORM has 16-bit samples");
  }
  {
    std::string odd_size = good;
    odd_size[9] = 0x0B;
    EXPECT_ERROR_CONTAINS(ParseHtkParameters(odd_size, "s.htk"), "sampSize must be a positive multiple of 4");
  }
  {
    std::string nan = good;
    nan[28] = static_cast<char>(0x7F);  // frame 1, value 1 = 0x7FC80000: a NaN
    EXPECT_ERROR_CONTAINS(ParseHtkParameters(nan, "n.htk"), "n.htk: frame 1, value 1: expected a finite float32");
  }
  {
    // The fixture's header in little-endian order: named as such.
    std::string little = good;
    for (const auto& [begin, size] : {std::pair<int, int>{0, 4}, {4, 4}, {8, 2}, {10, 2}}) {
      std::reverse(little.begin() + begin, little.begin() + begin + size);
    }
    EXPECT_ERROR_CONTAINS(ParseHtkParameters(little, "le.htk"), "reads correctly as little-endian");
  }
  EXPECT_ERROR_CONTAINS(ReadHtkParameters("/nonexistent/x.htk"), "/nonexistent/x.htk: cannot open for reading");
}

TEST(HtkParameters, FailedWriteLeavesTargetIntact) {
  const auto dir = TestDir("hmm");
  WriteHtkParameters(FixtureParameters(), dir / "x.htk");
  HtkParameters bad = FixtureParameters();
  bad.samples(1, 2) = std::numeric_limits<double>::infinity();
  EXPECT_ERROR_CONTAINS(WriteHtkParameters(bad, dir / "x.htk"), "frame 1, value 2: expected a finite float32 value");
  bad.samples(1, 2) = 1e39;  // finite in double, not in float32
  EXPECT_ERROR_CONTAINS(FormatHtkParameters(bad), "frame 1, value 2");
  bad = FixtureParameters();
  bad.sample_period_100ns = 0;
  EXPECT_ERROR_CONTAINS(WriteHtkParameters(bad, dir / "x.htk"), "sample period must be > 0");
  EXPECT_EQ(ReadFile(dir / "x.htk"), HandWrittenFixture());
  int files = 0;
  for ([[maybe_unused]] const auto& entry : std::filesystem::directory_iterator(dir)) ++files;
  EXPECT_EQ(files, 1);  // no temporary file left behind
}

}  // namespace
}  // namespace facework
