#include "capture/c3d_io.h"

#include <gtest/gtest.h>
#include <unistd.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {
namespace fs = std::filesystem;

// The shared reference C3D files (../shared/data/c3d beside the source tree).
fs::path C3dDataDir() { return fs::path(FACEWORK_SHARED_DATA_DIR) / "c3d"; }

#define SKIP_WITHOUT_SHARED_C3D()                                                                  \
  do {                                                                                             \
    if (!fs::is_directory(C3dDataDir())) {                                                         \
      GTEST_SKIP() << "shared C3D files not found at " << C3dDataDir()                             \
                   << " (FACEWORK_SHARED_DATA_DIR); the real-file checks need ../shared/data/c3d"; \
    }                                                                                              \
  } while (false)

fs::path TempDir() {
  const fs::path dir = fs::temp_directory_path() / ("facework_c3d_io_" + std::to_string(::getpid()));
  fs::create_directories(dir);
  return dir;
}

void WriteBytes(const fs::path& path, const std::string& bytes) {
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
}

int64_t CountGaps(const MarkerSet& set) {
  int64_t n = 0;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) n += set.IsValid(f, m) ? 0 : 1;
  }
  return n;
}

int64_t CountFilled(const MarkerSet& set) {
  int64_t n = 0;
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) n += set.IsFilled(f, m) ? 1 : 0;
  }
  return n;
}

// An independent look at an Intel (processor 84) file: the residual words of
// every point, found from the header alone (word 2 points, word 3 analog
// values per frame, words 4-5 frame range, words 7-8 scale, word 9 data
// start), without the parameter section the reader relies on.
std::vector<int> RawResidualWordsOfIntelFile(const fs::path& path) {
  const std::string d = ReadFile(path);
  const auto u16 = [&](size_t o) {
    return static_cast<int>(static_cast<uint8_t>(d[o]) | (static_cast<uint8_t>(d[o + 1]) << 8));
  };
  float scale;
  std::memcpy(&scale, d.data() + 12, 4);
  const int points = u16(2), analog = u16(4), frames = u16(8) - u16(6) + 1;
  const size_t word = scale < 0 ? 4 : 2;
  const size_t frame_bytes = (4 * points + analog) * word;
  const size_t start = (u16(16) - 1) * size_t{512};
  std::vector<int> words;
  for (int f = 0; f < frames; ++f) {
    for (int p = 0; p < points; ++p) {
      const size_t o = start + f * frame_bytes + (4 * p + 3) * word;
      if (word == 4) {
        float v;
        std::memcpy(&v, d.data() + o, 4);
        words.push_back(static_cast<int>(std::lround(v)));
      } else {
        words.push_back(static_cast<int16_t>(u16(o)));
      }
    }
  }
  return words;
}

// Expects that reading `path` throws facework::Error whose message names the
// file and holds every fragment.
void ExpectReadError(const fs::path& path, const std::vector<std::string>& fragments,
                     const C3dReadOptions& options = {}) {
  try {
    ReadC3d(path, options);
    ADD_FAILURE() << "read " << path << " without an error";
  } catch (const Error& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find(path.string()), std::string::npos) << message;
    EXPECT_EQ(message.find('\n'), std::string::npos) << message;
    for (const std::string& fragment : fragments) {
      EXPECT_NE(message.find(fragment), std::string::npos) << "expected " << fragment << " in: " << message;
    }
  }
}

// A set with every kind of sample: 300 markers (so POINT:LABELS continues in
// LABELS2), a long label, descriptions, gaps, filled samples, residuals and
// camera masks beyond 7 cameras, at a rate that is not a float.
MarkerSet MakeSyntheticSet(int num_markers, int64_t num_frames) {
  std::vector<std::string> labels;
  for (int m = 0; m < num_markers; ++m) labels.push_back("m" + std::to_string(1000 + m).substr(1));
  if (num_markers > 1) labels[1] = "a_rather_long_label_for_one_forehead_bead_042";
  MarkerSet set = MakeMarkerSet(labels, TimeBase(59.94, 1000 / 59.94), num_frames);
  set.first_frame = 1001;
  for (int m = 0; m < num_markers; ++m) set.descriptions[m] = m % 3 == 0 ? "" : "bead " + std::to_string(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> coordinate(-1.5, 1.5);
  std::uniform_real_distribution<double> residual(0.05e-3, 2e-3);
  std::uniform_int_distribution<uint32_t> cameras(0, 1023);
  for (int64_t f = 0; f < num_frames; ++f) {
    for (int m = 0; m < num_markers; ++m) {
      const Eigen::Vector3d p(coordinate(rng), coordinate(rng), coordinate(rng));
      const int kind = static_cast<int>((f * 7 + m * 3) % 10);
      if (kind == 0) {
        set.SetGap(f, m);
      } else if (kind == 1) {
        set.SetFilled(f, m, p);
      } else if (kind == 2) {
        set.SetMeasured(f, m, p, std::numeric_limits<double>::quiet_NaN(), cameras(rng));
      } else {
        set.SetMeasured(f, m, p, residual(rng), cameras(rng));
      }
    }
  }
  return set;
}

// Positions within float32 rounding of millimetres, the same flags and masks
// (first 7 cameras), residuals within residual_tolerance_m.
void ExpectSameMarkers(const MarkerSet& expected, const MarkerSet& actual, double residual_tolerance_m) {
  ASSERT_EQ(actual.labels, expected.labels);
  ASSERT_EQ(actual.num_frames(), expected.num_frames());
  int64_t mismatches = 0;
  for (int64_t f = 0; f < expected.num_frames(); ++f) {
    for (int m = 0; m < expected.num_markers(); ++m) {
      bool same = actual.IsValid(f, m) == expected.IsValid(f, m) && actual.IsFilled(f, m) == expected.IsFilled(f, m);
      if (same && expected.IsValid(f, m)) {
        const Eigen::Vector3d e = expected.Position(f, m), a = actual.Position(f, m);
        for (int k = 0; k < 3; ++k) same = same && std::fabs(a[k] - e[k]) <= std::fabs(e[k]) * 6e-8 + 1e-12;
      }
      if (same && expected.IsValid(f, m) && !expected.IsFilled(f, m)) {
        same = (actual.camera_mask(f, m) & 0x7fu) == (expected.camera_mask(f, m) & 0x7fu);
        if (std::isfinite(expected.residual_m(f, m))) {
          same = same && std::fabs(actual.residual_m(f, m) - expected.residual_m(f, m)) <= residual_tolerance_m;
        }
      }
      if (!same && ++mismatches <= 5) ADD_FAILURE() << "frame " << f << " marker " << expected.labels[m] << " differs";
    }
  }
  EXPECT_EQ(mismatches, 0);
}

TEST(C3dIo, Sample01SixEncodingsAgree) {
  SKIP_WITHOUT_SHARED_C3D();
  // PC / SGI (MIPS) / DEC x integer / real: one trial stored six ways.
  const fs::path dir = C3dDataDir() / "sample01";
  const MarkerSet reference = ReadC3d(dir / "Eb015pi.c3d");
  const double scale_m = 0.0833333358168602e-3;  // POINT:SCALE of the integer files
  EXPECT_EQ(reference.num_markers(), 26);
  EXPECT_EQ(reference.num_frames(), 450);
  EXPECT_EQ(reference.positions.time_base().rate_hz(), 50.0);
  EXPECT_EQ(reference.positions.time_base().offset_s(), 0.0);
  EXPECT_EQ(reference.first_frame, 1);
  EXPECT_EQ(reference.labels[0], "RFT1");
  EXPECT_EQ(reference.labels[22], "PV1");
  EXPECT_EQ(reference.labels[25], "pv4");
  EXPECT_EQ(reference.descriptions[0], "DIST/LAT FOOT");
  EXPECT_EQ(reference.descriptions[25], "");  // POINT:DESCRIPTIONS holds only 20
  // Counts from an independent Python parse of the files: 226 invalid
  // (residual -1) point-frames, 19 valid with residual 0.
  EXPECT_EQ(CountGaps(reference), 226);
  EXPECT_EQ(CountFilled(reference), 19);
  const Eigen::Vector3d first = reference.Position(0, 0);
  EXPECT_NEAR(first.x(), 248.58334074e-3, 1e-9);
  EXPECT_NEAR(first.y(), 226.83334009e-3, 1e-9);
  EXPECT_NEAR(first.z(), 37.41666778e-3, 1e-9);
  EXPECT_NEAR(reference.residual_m(0, 0), 16 * scale_m, 1e-12);  // word 15888 = 62 << 8 | 16
  EXPECT_EQ(reference.camera_mask(0, 0), 62u);

  const MarkerSet pc_real = ReadC3d(dir / "Eb015pr.c3d");
  for (const char* name : {"Eb015pr.c3d", "Eb015si.c3d", "Eb015sr.c3d", "Eb015vi.c3d", "Eb015vr.c3d"}) {
    SCOPED_TRACE(name);
    const MarkerSet set = ReadC3d(dir / name);
    ASSERT_EQ(set.labels, reference.labels);
    ASSERT_EQ(set.num_frames(), 450);
    EXPECT_EQ(set.positions.time_base(), reference.positions.time_base());
    EXPECT_EQ(set.descriptions, reference.descriptions);
    double max_difference = 0;
    for (int64_t f = 0; f < 450; ++f) {
      for (int m = 0; m < 26; ++m) {
        ASSERT_EQ(set.positions.flags(f, 3 * m), reference.positions.flags(f, 3 * m)) << f << " " << m;
        if (!set.IsValid(f, m)) continue;
        max_difference =
            std::max(max_difference, (set.Position(f, m) - reference.Position(f, m)).cwiseAbs().maxCoeff());
        EXPECT_EQ(set.camera_mask(f, m), reference.camera_mask(f, m));
        EXPECT_NEAR(set.residual_m(f, m), reference.residual_m(f, m), 1e-12);
      }
    }
    // Within the integer files' quantisation.
    EXPECT_LE(max_difference, 0.5 * scale_m);
    // The real files agree to the bit: the DEC (VAX F) conversion is exact.
    if (std::string(name).find("r.c3d") != std::string::npos) {
      EXPECT_TRUE(set.positions == pc_real.positions);
    }
  }
}

// The 4 bytes of a VAX F_floating value: sign, exponent (bias 128), 23-bit
// fraction; the word holding sign and exponent comes first, each word
// little-endian.
std::string VaxFloatBytes(bool negative, int exponent, uint32_t fraction) {
  const uint32_t high = (negative ? 0x8000u : 0u) | (static_cast<uint32_t>(exponent) << 7) | (fraction >> 16);
  const uint32_t low = fraction & 0xffffu;
  return {static_cast<char>(high & 0xff), static_cast<char>(high >> 8), static_cast<char>(low & 0xff),
          static_cast<char>(low >> 8)};
}

TEST(C3dIo, DecFloatsAreDecodedExactly) {
  SKIP_WITHOUT_SHARED_C3D();
  // Edge values patched into the first points of a real DEC float file,
  // where converting by reinterpreting as IEEE and dividing by 4 fails: the
  // largest VAX value (IEEE exponent 255 would be Inf/NaN), a tiny one (an
  // IEEE denormal), -1, and the reserved operand (sign set, exponent 0).
  std::string bytes = ReadFile(C3dDataDir() / "sample01" / "Eb015vr.c3d");
  const size_t data = 10 * 512;  // POINT:DATA_START is block 11
  bytes.replace(data + 0, 4, VaxFloatBytes(false, 255, 0x7fffff));
  bytes.replace(data + 4, 4, VaxFloatBytes(false, 1, 1));
  bytes.replace(data + 8, 4, VaxFloatBytes(true, 129, 0));
  bytes.replace(data + 16, 4, VaxFloatBytes(true, 0, 0));
  const fs::path path = TempDir() / "dec_edges.c3d";
  WriteBytes(path, bytes);
  const MarkerSet set = ReadC3d(path);
  ASSERT_TRUE(set.IsValid(0, 0));
  EXPECT_EQ(set.Position(0, 0).x(), std::ldexp(double{0xffffff}, 255 - 152) * 1e-3);
  EXPECT_EQ(set.Position(0, 0).y(), std::ldexp(double{0x800001}, 1 - 152) * 1e-3);
  EXPECT_EQ(set.Position(0, 0).z(), -1e-3);
  EXPECT_FALSE(set.IsValid(0, 1));  // a reserved operand is no coordinate
  EXPECT_TRUE(set.IsValid(1, 1));
  fs::remove_all(path.parent_path());
}

TEST(C3dIo, Sample02SixEncodingsAgree) {
  SKIP_WITHOUT_SHARED_C3D();
  const fs::path dir = C3dDataDir() / "sample02";
  const MarkerSet reference = ReadC3d(dir / "pc_int.c3d");
  const double scale_m = 0.28118187189102173e-3;
  EXPECT_EQ(reference.num_markers(), 36);
  EXPECT_EQ(reference.num_frames(), 89);
  EXPECT_EQ(reference.positions.time_base().rate_hz(), 50.0);
  EXPECT_EQ(reference.labels[0], "RFT1");
  EXPECT_EQ(reference.labels[35], reference.labels.back());
  EXPECT_EQ(CountGaps(reference), 228);
  EXPECT_EQ(CountFilled(reference), 4);
  const Eigen::Vector3d last = reference.Position(88, 35);
  EXPECT_NEAR(last.x(), -26.43109596e-3, 1e-9);
  EXPECT_NEAR(last.y(), 2280.38498104e-3, 1e-9);
  EXPECT_NEAR(last.z(), 984.13655162e-3, 1e-9);
  for (const char* name : {"pc_real.c3d", "sgi_int.c3d", "sgi_real.c3d", "DEC_INT.C3D", "Dec_real.c3d"}) {
    SCOPED_TRACE(name);
    // sgi_int.c3d's last next-parameter pointer is byte-swapped (0x3f01 for
    // 0x013f): it points past the parameter section and must end the chain.
    const MarkerSet set = ReadC3d(dir / name);
    ASSERT_EQ(set.labels, reference.labels);
    ASSERT_EQ(set.num_frames(), 89);
    for (int64_t f = 0; f < 89; ++f) {
      for (int m = 0; m < 36; ++m) {
        ASSERT_EQ(set.positions.flags(f, 3 * m), reference.positions.flags(f, 3 * m));
        if (!set.IsValid(f, m)) continue;
        // These files were converted from one another with different
        // rounding: they agree to one integer step.
        EXPECT_LE((set.Position(f, m) - reference.Position(f, m)).cwiseAbs().maxCoeff(), scale_m * 1.0001);
        // DEC_INT.C3D differs from the others by one camera bit in 96
        // samples (its own content; an independent parse sees the same).
        if (std::string(name) != "DEC_INT.C3D") {
          EXPECT_EQ(set.camera_mask(f, m), reference.camera_mask(f, m));
        }
      }
    }
  }
}

TEST(C3dIo, VendorFiles) {
  SKIP_WITHOUT_SHARED_C3D();
  // Vicon Nexus: float, 38 analog channels at 20 samples per frame
  // interleaved; every valid point has residual 0 (filtered data).
  const fs::path vicon_path = C3dDataDir() / "Vicon.c3d";
  const MarkerSet vicon = ReadC3d(vicon_path);
  EXPECT_EQ(vicon.num_markers(), 51);
  EXPECT_EQ(vicon.num_frames(), 580);
  EXPECT_EQ(vicon.positions.time_base().rate_hz(), 100.0);
  EXPECT_EQ(vicon.first_frame, 1);
  EXPECT_EQ(vicon.labels[0], "boite:gauche_ext");
  EXPECT_EQ(vicon.labels[8], "Daphnee:ASISr");
  EXPECT_EQ(vicon.labels[50], "Daphnee:LATH");
  EXPECT_EQ(CountGaps(vicon), 305);
  EXPECT_EQ(CountFilled(vicon), 51 * 580 - 305);
  const Eigen::Vector3d p = vicon.Position(0, 0);
  EXPECT_NEAR(p.x(), 44.16278839e-3, 1e-9);
  EXPECT_NEAR(p.y(), -276.86193848e-3, 1e-9);
  EXPECT_NEAR(p.z(), 675.69683838e-3, 1e-9);
  C3dReadOptions measured;
  measured.zero_residual_is_filled = false;
  const MarkerSet vicon_measured = ReadC3d(vicon_path, measured);
  EXPECT_EQ(CountGaps(vicon_measured), 305);
  EXPECT_EQ(CountFilled(vicon_measured), 0);
  EXPECT_EQ(vicon_measured.residual_m(0, 0), 0.0);

  // The independent header-only scan of the residual words agrees.
  const std::vector<int> words = RawResidualWordsOfIntelFile(vicon_path);
  ASSERT_EQ(words.size(), 51u * 580u);
  EXPECT_EQ(std::count_if(words.begin(), words.end(), [](int w) { return w < 0; }), 305);
  const std::vector<int> eb_words = RawResidualWordsOfIntelFile(C3dDataDir() / "sample01" / "Eb015pi.c3d");
  EXPECT_EQ(std::count_if(eb_words.begin(), eb_words.end(), [](int w) { return w < 0; }), 226);
  EXPECT_EQ(std::count_if(eb_words.begin(), eb_words.end(), [](int w) { return w >= 0 && (w & 0xff) == 0; }), 19);

  // Qualisys: starts at raw frame 705; one marker (R_SCAP) is all residual 0.
  const MarkerSet qualisys = ReadC3d(C3dDataDir() / "Qualisys.c3d");
  EXPECT_EQ(qualisys.num_markers(), 55);
  EXPECT_EQ(qualisys.num_frames(), 340);
  EXPECT_EQ(qualisys.positions.time_base().rate_hz(), 200.0);
  EXPECT_EQ(qualisys.first_frame, 705);
  EXPECT_DOUBLE_EQ(qualisys.positions.time_base().offset_s(), 704 / 200.0);
  EXPECT_EQ(qualisys.labels[0], "L_IAS");
  EXPECT_EQ(qualisys.labels[54], "R_SAJ");
  EXPECT_EQ(CountGaps(qualisys), 0);
  EXPECT_EQ(CountFilled(qualisys), 340);
  EXPECT_EQ(qualisys.labels[8], "R_SCAP");
  EXPECT_TRUE(qualisys.IsFilled(100, 8));
  EXPECT_NEAR(qualisys.residual_m(0, 0), 19 * 0.07623225450515747e-3, 1e-12);

  // Optotrak: POINT:FRAMES says 1149 but the file (trimmed by its
  // distributor) holds 29 complete frames.
  const fs::path optotrak_path = C3dDataDir() / "Optotrak.c3d";
  ExpectReadError(optotrak_path, {"truncated data", "29 complete frames", "expected 1149"});
  C3dReadOptions truncated;
  truncated.allow_truncated_data = true;
  const MarkerSet optotrak = ReadC3d(optotrak_path, truncated);
  EXPECT_EQ(optotrak.num_markers(), 54);
  EXPECT_EQ(optotrak.num_frames(), 29);
  EXPECT_EQ(optotrak.positions.time_base().rate_hz(), 30.0);
  EXPECT_EQ(optotrak.labels[0], "Marker_1");
  EXPECT_EQ(optotrak.labels[53], "Marker_54");
  EXPECT_EQ(optotrak.descriptions[0], "");  // POINT:DESCRIPTIONS has dims [0, 54]
  EXPECT_EQ(CountGaps(optotrak), 59);       // Marker_52, Marker_53: all 29; Marker_54: 1
  EXPECT_FALSE(optotrak.IsValid(0, 51));
  EXPECT_EQ(optotrak.camera_mask(0, 0), 1u);  // word 383 = 1 << 8 | 127
  EXPECT_NEAR(optotrak.residual_m(0, 0), 127 * 7.8661417961120605e-3, 1e-9);
}

TEST(C3dIo, RoundTrip) {
  const fs::path dir = TempDir();
  const MarkerSet set = MakeSyntheticSet(300, 40);
  const fs::path path = dir / "round_trip.c3d";
  WriteC3d(set, path);
  EXPECT_EQ(fs::file_size(path) % 512, 0u);
  const MarkerSet read = ReadC3d(path);
  EXPECT_EQ(read.labels, set.labels);
  EXPECT_EQ(read.descriptions, set.descriptions);
  EXPECT_EQ(read.first_frame, 1001);
  EXPECT_EQ(read.positions.time_base().rate_hz(), 59.94);
  EXPECT_EQ(read.positions.time_base().offset_s(), 1000 / 59.94);
  // Automatic scale: max(1500 mm / 32000, 2 mm / 255) = 0.047 mm.
  ExpectSameMarkers(set, read, 0.5 * 1.5 / 32000 + 1e-9);
  // A measured sample with an unknown residual stays measured.
  EXPECT_TRUE(read.IsValid(0, 2) && !read.IsFilled(0, 2));

  C3dWriteOptions fine;
  fine.point_scale_mm = 0.01;
  WriteC3d(set, path, fine);
  const MarkerSet read_fine = ReadC3d(path);
  ExpectSameMarkers(set, read_fine, 0.5e-5 + 1e-10);

  // A second trip changes nothing at all.
  const fs::path again = dir / "again.c3d";
  WriteC3d(read_fine, again, fine);
  const MarkerSet read_again = ReadC3d(again);
  EXPECT_TRUE(read_again.positions == read_fine.positions);
  EXPECT_EQ(read_again.camera_mask, read_fine.camera_mask);
  for (int64_t f = 0; f < set.num_frames(); ++f) {
    for (int m = 0; m < set.num_markers(); ++m) {
      if (read_fine.IsValid(f, m) && !read_fine.IsFilled(f, m)) {
        EXPECT_NEAR(read_again.residual_m(f, m), read_fine.residual_m(f, m), 1e-15);
      }
    }
  }
  fs::remove_all(dir);
}

// The bytes of a written file against the C3D specification (C3D.org's
// "The C3D File Format User Guide"), read here without our reader: the
// header's words, the parameter section's header and its group and
// parameter records, and the data section's size; what other tools rely on.
TEST(C3dIo, WrittenFileFollowsTheSpecLayout) {
  const MarkerSet set = MakeSyntheticSet(300, 40);
  const fs::path path = TempDir() / "layout.c3d";
  WriteC3d(set, path);
  const std::string bytes = ReadFile(path);
  ASSERT_GE(bytes.size(), 1024u);
  const auto u8 = [&](size_t at) { return static_cast<uint8_t>(bytes.at(at)); };
  const auto i8 = [&](size_t at) { return static_cast<int8_t>(bytes.at(at)); };
  const auto i16 = [&](size_t at) {
    int16_t v;
    std::memcpy(&v, bytes.data() + at, 2);
    return v;
  };
  const auto f32 = [&](size_t at) {
    float v;
    std::memcpy(&v, bytes.data() + at, 4);
    return v;
  };
  // Header (block 1, 16-bit words, 1-based as the guide numbers them).
  const int parameter_block = u8(0);
  EXPECT_EQ(u8(1), 0x50);  // the key
  EXPECT_EQ(i16(2), set.num_markers());
  EXPECT_EQ(i16(4), 0);  // analog measurements
  EXPECT_EQ(i16(6), set.first_frame);
  EXPECT_EQ(i16(8), set.first_frame + set.num_frames() - 1);
  const float scale = f32(12);
  EXPECT_LT(scale, 0.0f);  // negative: floating-point data
  const int data_block = i16(16);
  EXPECT_NEAR(f32(20), 59.94f, 1e-4);
  // Parameter section: its own header, then records.
  const size_t start = 512 * static_cast<size_t>(parameter_block - 1);
  EXPECT_EQ(u8(start + 1), 0x50);
  const int parameter_blocks = u8(start + 2);
  EXPECT_EQ(u8(start + 3), 84);  // processor type: Intel
  EXPECT_EQ(data_block, parameter_block + parameter_blocks);
  std::map<int, std::string> groups;
  std::map<std::string, std::pair<int, std::vector<int>>> parameters;  // name -> (type, dims)
  std::map<std::string, size_t> data_at;
  size_t at = start + 4;
  while (true) {
    const int name_length = std::abs(i8(at));
    const int id = i8(at + 1);
    if (name_length == 0 || id == 0) break;
    const std::string name = bytes.substr(at + 2, static_cast<size_t>(name_length));
    const size_t next_at = at + 2 + static_cast<size_t>(name_length);
    const int offset = i16(next_at);
    if (id < 0) {
      groups[-id] = name;
    } else {
      const int type = i8(next_at + 2);
      const int dims = u8(next_at + 3);
      std::vector<int> d;
      for (int k = 0; k < dims; ++k) d.push_back(u8(next_at + 4 + static_cast<size_t>(k)));
      const std::string key = StrCat(id, ":", name);
      parameters[key] = {type, d};
      data_at[key] = next_at + 4 + static_cast<size_t>(dims);
    }
    if (offset == 0) break;
    at = next_at + static_cast<size_t>(offset);
    ASSERT_LT(at, 512 * static_cast<size_t>(data_block - 1));
  }
  int point = -1;
  for (const auto& [id, name] : groups) {
    if (name == "POINT") point = id;
  }
  ASSERT_GT(point, 0) << "no POINT group";
  const auto param = [&](const std::string& name) { return StrCat(point, ":", name); };
  for (const char* name : {"USED", "SCALE", "RATE", "DATA_START", "FRAMES", "LABELS", "UNITS"}) {
    EXPECT_EQ(parameters.count(param(name)), 1u) << name;
  }
  EXPECT_EQ(parameters[param("USED")].first, 2);  // int16
  EXPECT_EQ(i16(data_at[param("USED")]), set.num_markers());
  EXPECT_EQ(parameters[param("SCALE")].first, 4);  // float
  EXPECT_EQ(f32(data_at[param("SCALE")]), scale);
  EXPECT_EQ(i16(data_at[param("DATA_START")]), data_block);
  EXPECT_EQ(i16(data_at[param("FRAMES")]), set.num_frames());
  EXPECT_NEAR(f32(data_at[param("RATE")]), 59.94f, 1e-4);
  const auto& [label_type, label_dims] = parameters[param("LABELS")];
  EXPECT_EQ(label_type, -1);  // characters
  ASSERT_EQ(label_dims.size(), 2u);
  // 300 labels: 255 in LABELS (a dimension is one byte), the rest in LABELS2.
  EXPECT_EQ(label_dims[1], 255);
  ASSERT_EQ(parameters.count(param("LABELS2")), 1u);
  EXPECT_EQ(parameters[param("LABELS2")].second.at(1), set.num_markers() - 255);
  const std::string first_label =
      bytes.substr(data_at[param("LABELS")], static_cast<size_t>(label_dims[0]));
  EXPECT_EQ(first_label.substr(0, set.labels[0].size()), set.labels[0]);
  EXPECT_EQ(first_label.find_first_not_of(' ', set.labels[0].size()), std::string::npos);  // space-padded
  // Data: frames x points x (x, y, z, residual/cameras) floats, whole blocks.
  const size_t data_bytes = static_cast<size_t>(set.num_frames()) * set.num_markers() * 4 * 4;
  EXPECT_GE(bytes.size(), 512 * static_cast<size_t>(data_block - 1) + data_bytes);
  EXPECT_LT(bytes.size(), 512 * static_cast<size_t>(data_block - 1) + data_bytes + 512);
  fs::remove_all(path.parent_path());
}

TEST(C3dIo, RoundTripOfRealFile) {
  SKIP_WITHOUT_SHARED_C3D();
  // A DEC real file written back as Intel float with the original scale.
  const MarkerSet dec = ReadC3d(C3dDataDir() / "sample01" / "Eb015vr.c3d");
  const fs::path path = TempDir() / "eb015.c3d";
  C3dWriteOptions options;
  options.point_scale_mm = 0.0833333358168602;
  WriteC3d(dec, path, options);
  const MarkerSet read = ReadC3d(path);
  EXPECT_EQ(read.descriptions, dec.descriptions);
  EXPECT_EQ(read.positions.time_base(), dec.positions.time_base());
  ExpectSameMarkers(dec, read, 1e-12);
  fs::remove_all(path.parent_path());
}

TEST(C3dIo, Empty) {
  const fs::path path = TempDir() / "empty.c3d";
  const MarkerSet no_frames = MakeMarkerSet({"a", "b"}, TimeBase(100.0), 0);
  WriteC3d(no_frames, path);
  const MarkerSet read = ReadC3d(path);
  EXPECT_EQ(read.labels, no_frames.labels);
  EXPECT_EQ(read.num_frames(), 0);
  const MarkerSet no_markers = MakeMarkerSet({}, TimeBase(100.0), 5);
  WriteC3d(no_markers, path);
  EXPECT_EQ(ReadC3d(path).num_markers(), 0);
  EXPECT_EQ(ReadC3d(path).num_frames(), 5);
  fs::remove_all(path.parent_path());
}

TEST(C3dIo, LongCapture) {
  // Past 16 bits the frame range lives in TRIAL:ACTUAL_START/END_FIELD and
  // POINT:LONG_FRAMES; the header and POINT:FRAMES saturate at 65535.
  MarkerSet set = MakeMarkerSet({"bead"}, TimeBase(100.0, 69999 / 100.0), 70000);
  set.first_frame = 70000;
  for (int64_t f = 0; f < set.num_frames(); f += 7) set.SetMeasured(f, 0, Eigen::Vector3d(0.1, 0.2, f * 1e-6), 1e-4, 3);
  const fs::path path = TempDir() / "long.c3d";
  WriteC3d(set, path);
  const MarkerSet read = ReadC3d(path);
  EXPECT_EQ(read.num_frames(), 70000);
  EXPECT_EQ(read.first_frame, 70000);
  EXPECT_EQ(read.positions.time_base(), set.positions.time_base());
  ExpectSameMarkers(set, read, 1e-6);
  fs::remove_all(path.parent_path());
}

TEST(C3dIo, InvalidInput) {
  const fs::path dir = TempDir();
  const fs::path good = dir / "good.c3d";
  WriteC3d(MakeSyntheticSet(300, 12), good);
  const std::string bytes = ReadFile(good);
  const fs::path bad = dir / "bad.c3d";
  const auto with = [&](size_t offset, std::initializer_list<uint8_t> patch) {
    std::string b = bytes;
    for (const uint8_t v : patch) b[offset++] = static_cast<char>(v);
    WriteBytes(bad, b);
  };

  WriteBytes(bad, bytes.substr(0, 100));
  ExpectReadError(bad, {"truncated", "512-byte header"});
  with(1, {0x00});
  ExpectReadError(bad, {"byte 1", "check byte 0x50", "got 0x00"});
  with(0, {0});
  ExpectReadError(bad, {"byte 0", "parameter block pointer is 0"});
  with(0, {250});
  ExpectReadError(bad, {"byte 0", "parameter block pointer 250", "beyond the end"});
  with(512 + 3, {99});
  ExpectReadError(bad, {"byte 515", "unknown processor type 99"});
  with(16, {0xff, 0xff});
  ExpectReadError(bad, {"header word 9", "data start block 65535", "beyond the end"});
  with(16, {0x02, 0x00});
  ExpectReadError(bad, {"header word 9", "not after the parameter section"});
  with(2, {0x2d, 0x01});  // 301 points in the header, 300 in POINT:USED
  ExpectReadError(bad, {"inconsistent point counts", "301", "300"});
  {
    // 301 points in the header and in POINT:USED, 300 labels.
    const size_t used = bytes.find(std::string("\xfc\x01USED", 6));
    ASSERT_NE(used, std::string::npos);
    std::string b = bytes;
    b[2] = 0x2d;
    b[3] = 0x01;
    b[used + 10] = 0x2d;
    b[used + 11] = 0x01;
    WriteBytes(bad, b);
    ExpectReadError(bad, {"POINT:LABELS", "300 labels for 301 points"});
  }
  const size_t data_start = (static_cast<uint8_t>(bytes[16]) - 1) * size_t{512};
  WriteBytes(bad, bytes.substr(0, data_start + 5 * 300 * 16 + 7));
  ExpectReadError(bad, {"truncated data", "5 complete frames", "expected 12"});

  // Random damage: every outcome is a set or a facework::Error, nothing else.
  const fs::path small = dir / "small.c3d";
  WriteC3d(MakeSyntheticSet(6, 10), small);
  const std::string small_bytes = ReadFile(small);
  std::mt19937 rng(3);
  int errors = 0;
  for (int trial = 0; trial < 1000; ++trial) {
    std::string b = small_bytes;
    const int edits = 1 + trial % 4;
    for (int e = 0; e < edits; ++e) {
      const size_t region = trial % 3 == 0 ? b.size() : std::min<size_t>(b.size(), 1536);
      b[rng() % region] = static_cast<char>(rng() & 0xff);
    }
    if (trial % 5 == 0) b.resize(rng() % b.size());
    WriteBytes(bad, b);
    try {
      const MarkerSet set = ReadC3d(bad);
      set.Check();
    } catch (const Error& e) {
      ++errors;
      ASSERT_NE(std::string(e.what()).find(bad.string()), std::string::npos) << e.what();
    } catch (const std::exception& e) {
      FAIL() << "trial " << trial << ": not a facework::Error: " << e.what();
    }
  }
  EXPECT_GT(errors, 100);
  fs::remove_all(dir);
}

TEST(C3dIo, InvalidSetOrOptions) {
  const fs::path path = TempDir() / "never.c3d";
  MarkerSet set = MakeSyntheticSet(3, 4);
  set.first_frame = 0;
  EXPECT_THROW(WriteC3d(set, path), Error);
  set.first_frame = 1;
  set.labels[0] = std::string(256, 'x');
  set.positions = Trajectory(set.positions.time_base(), MarkerChannelNames(set.labels), 4);
  EXPECT_THROW(WriteC3d(set, path), Error);
  C3dWriteOptions options;
  options.point_scale_mm = -1;
  EXPECT_THROW(WriteC3d(MakeSyntheticSet(3, 4), path, options), Error);
  EXPECT_FALSE(fs::exists(path));
  fs::remove_all(path.parent_path());
}

}  // namespace
}  // namespace facework
