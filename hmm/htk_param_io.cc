#include "hmm/htk_param_io.h"

#include <array>
#include <cfloat>
#include <cmath>
#include <cstring>
#include <limits>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

constexpr std::array<const char*, 13> kBaseKindNames = {"WAVEFORM", "LPC",  "LPREFC", "LPCEPSTRA", "LPDELCEP",
                                                        "IREFC",    "MFCC", "FBANK",  "MELSPEC",   "USER",
                                                        "DISCRETE", "PLP",  "ANON"};

struct Qualifier {
  char letter;
  uint16_t bit;
};
constexpr std::array<Qualifier, 10> kQualifiers = {{{'E', kHtkQualE},
                                                     {'N', kHtkQualN},
                                                     {'D', kHtkQualD},
                                                     {'A', kHtkQualA},
                                                     {'C', kHtkQualC},
                                                     {'Z', kHtkQualZ},
                                                     {'K', kHtkQualK},
                                                     {'0', kHtkQual0},
                                                     {'V', kHtkQualV},
                                                     {'T', kHtkQualT}}};

constexpr size_t kHeaderBytes = 12;

uint32_t ReadBigEndian32(const unsigned char* p) {
  return (uint32_t{p[0]} << 24) | (uint32_t{p[1]} << 16) | (uint32_t{p[2]} << 8) | uint32_t{p[3]};
}
uint16_t ReadBigEndian16(const unsigned char* p) { return static_cast<uint16_t>((p[0] << 8) | p[1]); }
uint32_t ReadLittleEndian32(const unsigned char* p) {
  return (uint32_t{p[3]} << 24) | (uint32_t{p[2]} << 16) | (uint32_t{p[1]} << 8) | uint32_t{p[0]};
}
uint16_t ReadLittleEndian16(const unsigned char* p) { return static_cast<uint16_t>((p[1] << 8) | p[0]); }

void AppendBigEndian32(uint32_t value, std::string* out) {
  for (int shift = 24; shift >= 0; shift -= 8) out->push_back(static_cast<char>((value >> shift) & 0xff));
}
void AppendBigEndian16(uint16_t value, std::string* out) {
  out->push_back(static_cast<char>(value >> 8));
  out->push_back(static_cast<char>(value & 0xff));
}

bool HasSixteenBitSamples(uint16_t parm_kind) {
  const uint16_t base = parm_kind & kHtkBaseMask;
  return base == kHtkWaveform || base == kHtkIrefc || base == kHtkDiscrete || (parm_kind & kHtkQualC) != 0;
}

// True when the header read as little-endian describes exactly `size` bytes:
// a file written in the machine's order (HTK's NATURALWRITEORDER).
bool LooksLittleEndian(const unsigned char* p, size_t size) {
  const int64_t n = static_cast<int32_t>(ReadLittleEndian32(p));
  const int64_t bytes = static_cast<int16_t>(ReadLittleEndian16(p + 8));
  const uint16_t kind = ReadLittleEndian16(p + 10);
  const int64_t crc = (kind & kHtkQualK) != 0 ? 2 : 0;
  return n >= 0 && bytes > 0 && static_cast<int64_t>(size) == static_cast<int64_t>(kHeaderBytes) + n * bytes + crc;
}

}  // namespace

std::string FormatHtkParmKind(uint16_t parm_kind) {
  const uint16_t base = parm_kind & kHtkBaseMask;
  std::string text = base < kBaseKindNames.size() ? std::string(kBaseKindNames[base]) : std::to_string(base);
  for (const Qualifier& q : kQualifiers) {
    if ((parm_kind & q.bit) != 0) text += StrCat("_", q.letter);
  }
  return text;
}

uint16_t ParseHtkParmKind(std::string_view text) {
  const std::vector<std::string> parts = Split(text, '_');
  uint16_t kind = 0;
  bool found = false;
  for (size_t i = 0; i < kBaseKindNames.size(); ++i) {
    if (parts[0] == kBaseKindNames[i]) {
      kind = static_cast<uint16_t>(i);
      found = true;
    }
  }
  if (!found) {
    throw Error(StrCat("HTK parameter kind ", Quote(text), ": unknown base kind ", Quote(parts[0]),
                       "; expected one of ", Join(kBaseKindNames, ", ")));
  }
  for (size_t i = 1; i < parts.size(); ++i) {
    bool known = false;
    for (const Qualifier& q : kQualifiers) {
      if (parts[i].size() == 1 && parts[i][0] == q.letter) {
        kind |= q.bit;
        known = true;
      }
    }
    if (!known) {
      throw Error(StrCat("HTK parameter kind ", Quote(text), ": unknown qualifier ", Quote("_" + parts[i]),
                         "; expected _E, _N, _D, _A, _C, _Z, _K, _0, _V or _T"));
    }
  }
  return kind;
}

HtkParameters ParseHtkParameters(std::string_view bytes, const std::string& name_for_errors) {
  const auto* p = reinterpret_cast<const unsigned char*>(bytes.data());
  const std::string& name = name_for_errors;
  if (bytes.size() < kHeaderBytes) {
    throw Error(StrCat(name, ": truncated HTK parameter file: expected a 12-byte header, got ", bytes.size(),
                       " bytes"));
  }
  const int64_t num_frames = static_cast<int32_t>(ReadBigEndian32(p));
  const int32_t period = static_cast<int32_t>(ReadBigEndian32(p + 4));
  const int64_t frame_bytes = static_cast<int16_t>(ReadBigEndian16(p + 8));
  const uint16_t kind = ReadBigEndian16(p + 10);
  const std::string hint = LooksLittleEndian(p, bytes.size())
                               ? " (the header reads correctly as little-endian: HTK files are big-endian; "
                                 "was it written with NATURALWRITEORDER?)"
                               : "";
  if (num_frames < 0) throw Error(StrCat(name, ": HTK header: nSamples must be >= 0, got ", num_frames, hint));
  if (period <= 0) throw Error(StrCat(name, ": HTK header: sampPeriod must be > 0 (100 ns units), got ", period, hint));
  if ((kind & kHtkQualC) != 0) {
    throw Error(StrCat(name, ": compressed HTK parameter files (", FormatHtkParmKind(kind),
                       ", qualifier _C) are not supported; write them uncompressed (HCopy without _C)"));
  }
  if (HasSixteenBitSamples(kind)) {
    throw Error(StrCat(name, ": HTK parameter kind ", FormatHtkParmKind(kind),
                       " has 16-bit samples, which are not supported; expected float32 data (e.g. USER)"));
  }
  if (frame_bytes <= 0 || frame_bytes % 4 != 0) {
    throw Error(StrCat(name, ": HTK header: sampSize must be a positive multiple of 4 bytes (float32 values), got ",
                       frame_bytes, hint));
  }
  const int64_t crc_bytes = (kind & kHtkQualK) != 0 ? 2 : 0;
  const int64_t expected = static_cast<int64_t>(kHeaderBytes) + num_frames * frame_bytes + crc_bytes;
  if (static_cast<int64_t>(bytes.size()) != expected) {
    throw Error(StrCat(name, ": ", static_cast<int64_t>(bytes.size()) < expected ? "truncated" : "oversized",
                       " HTK parameter file: header says ", num_frames, " frames of ", frame_bytes, " bytes",
                       crc_bytes > 0 ? " plus a 2-byte CRC" : "", " (", expected, " bytes in all), got ", bytes.size(),
                       " bytes", hint));
  }
  HtkParameters result;
  result.sample_period_100ns = period;
  result.parm_kind = kind;
  const int64_t values = frame_bytes / 4;
  result.samples.resize(num_frames, values);
  const unsigned char* data = p + kHeaderBytes;
  for (int64_t t = 0; t < num_frames; ++t) {
    for (int64_t i = 0; i < values; ++i) {
      const uint32_t bits = ReadBigEndian32(data + 4 * (t * values + i));
      float value;
      std::memcpy(&value, &bits, sizeof(value));
      if (!std::isfinite(value)) {
        throw Error(StrCat(name, ": frame ", t, ", value ", i, ": expected a finite float32 sample, got ", value));
      }
      result.samples(t, i) = value;
    }
  }
  return result;
}

HtkParameters ReadHtkParameters(const std::filesystem::path& path) {
  return ParseHtkParameters(ReadFile(path), path.string());
}

std::string FormatHtkParameters(const HtkParameters& parameters) {
  const FrameMatrix& samples = parameters.samples;
  const uint16_t kind = parameters.parm_kind;
  if (parameters.sample_period_100ns <= 0) {
    throw Error(StrCat("HTK parameters: sample period must be > 0 (100 ns units), got ",
                       parameters.sample_period_100ns));
  }
  if ((kind & (kHtkQualC | kHtkQualK)) != 0 || HasSixteenBitSamples(kind)) {
    throw Error(StrCat("HTK parameters: cannot write kind ", FormatHtkParmKind(kind),
                       "; expected float32 data without _C (compression) or _K (CRC)"));
  }
  if (samples.cols() > std::numeric_limits<int16_t>::max() / 4) {
    throw Error(StrCat("HTK parameters: at most 8191 values per frame fit in sampSize (int16), got ",
                       samples.cols()));
  }
  if (samples.cols() == 0) throw Error("HTK parameters: expected at least one value per frame, got 0");
  if (samples.rows() > std::numeric_limits<int32_t>::max()) {
    throw Error(StrCat("HTK parameters: at most 2^31 - 1 frames fit in nSamples, got ", samples.rows()));
  }
  std::string out;
  out.reserve(kHeaderBytes + static_cast<size_t>(samples.size()) * 4);
  AppendBigEndian32(static_cast<uint32_t>(samples.rows()), &out);
  AppendBigEndian32(static_cast<uint32_t>(parameters.sample_period_100ns), &out);
  AppendBigEndian16(static_cast<uint16_t>(samples.cols() * 4), &out);
  AppendBigEndian16(kind, &out);
  for (int64_t t = 0; t < samples.rows(); ++t) {
    for (int64_t i = 0; i < samples.cols(); ++i) {
      const double value = samples(t, i);
      if (!std::isfinite(value) || std::abs(value) > static_cast<double>(FLT_MAX)) {
        throw Error(StrCat("HTK parameters: frame ", t, ", value ", i, ": expected a finite float32 value, got ",
                           value));
      }
      const float single = static_cast<float>(value);
      uint32_t bits;
      std::memcpy(&bits, &single, sizeof(bits));
      AppendBigEndian32(bits, &out);
    }
  }
  return out;
}

void WriteHtkParameters(const HtkParameters& parameters, const std::filesystem::path& path) {
  WriteFileAtomically(path, FormatHtkParameters(parameters));
}

}  // namespace facework
