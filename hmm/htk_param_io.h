#ifndef FACEWORK_HMM_HTK_PARAM_IO_H_
#define FACEWORK_HMM_HTK_PARAM_IO_H_

#include <cstdint>
#include <filesystem>
#include <string>
#include <string_view>

#include "hmm/delta_windows.h"

namespace facework {

// HTK parameter files (The HTK Book, section 5.10.1 "HTK Format Parameter
// Files"): a 12-byte header, then nSamples frames of sampSize bytes, all
// big-endian:
//   int32 nSamples     number of frames
//   int32 sampPeriod   frame period in 100 ns units (100 fps -> 100000)
//   int16 sampSize     bytes per frame (4 N for N float32 values)
//   int16 parmKind     base kind (low 6 bits) | qualifier bits
// followed by the frames as float32 values. With the _K qualifier a 2-byte
// CRC follows the data.
//
// Base kinds (e.g. 9 = USER, 6 = MFCC) and qualifiers, as octal bits:
//   _E 000100 energy          _N 000200 absolute energy suppressed
//   _D 000400 delta           _A 001000 acceleration
//   _C 002000 compressed      _Z 004000 zero mean
//   _K 010000 CRC checksum    _0 020000 0th cepstral coefficient
//   _V 040000 VQ index        _T 0100000 third differential

// Base kinds and qualifier bits of parmKind.
inline constexpr uint16_t kHtkWaveform = 0;
inline constexpr uint16_t kHtkIrefc = 5;
inline constexpr uint16_t kHtkUser = 9;
inline constexpr uint16_t kHtkDiscrete = 10;
inline constexpr uint16_t kHtkBaseMask = 077;
inline constexpr uint16_t kHtkQualE = 0100;
inline constexpr uint16_t kHtkQualN = 0200;
inline constexpr uint16_t kHtkQualD = 0400;
inline constexpr uint16_t kHtkQualA = 01000;
inline constexpr uint16_t kHtkQualC = 02000;
inline constexpr uint16_t kHtkQualZ = 04000;
inline constexpr uint16_t kHtkQualK = 010000;
inline constexpr uint16_t kHtkQual0 = 020000;
inline constexpr uint16_t kHtkQualV = 040000;
inline constexpr uint16_t kHtkQualT = 0100000;

// The contents of an HTK parameter file: one row per frame.
struct HtkParameters {
  // Frame period in HTK units of 100 ns (> 0): 100000 for 100 frames/s.
  int32_t sample_period_100ns = 100000;
  // parmKind: base kind | qualifiers, e.g. kHtkUser | kHtkQualD | kHtkQualA.
  uint16_t parm_kind = kHtkUser;
  // num_frames x values per frame, stored as float32 in the file.
  FrameMatrix samples;
};

// "USER_D_A" for kHtkUser | kHtkQualD | kHtkQualA; an unknown base kind is
// written as its number ("ANON" is 12). Qualifiers in HTK's order
// E N D A C Z K 0 V T.
std::string FormatHtkParmKind(uint16_t parm_kind);

// The inverse of FormatHtkParmKind, e.g. "MFCC_E_D_A"; throws
// facework::Error naming the text if the base kind or a qualifier is unknown.
uint16_t ParseHtkParmKind(std::string_view text);

// Parses the bytes of an HTK parameter file. Accepts float32 data of any base
// kind except WAVEFORM, IREFC and DISCRETE (16-bit samples), and the
// qualifiers above except _C; with _K the trailing 2-byte CRC is skipped, not
// verified. Throws facework::Error "<name_for_errors>: ..." when: the header
// is shorter than 12 bytes; nSamples < 0, sampPeriod <= 0, or sampSize is not
// a positive multiple of 4; the data is compressed (_C) or 16-bit; the size
// is not 12 + nSamples sampSize (+ 2 with _K), saying whether the file is
// truncated or too long, and hinting at little-endian headers; a sample is
// NaN or infinite (naming the frame and value index).
HtkParameters ParseHtkParameters(std::string_view bytes, const std::string& name_for_errors);

// Reads and parses the file at path; messages start with path.string().
HtkParameters ReadHtkParameters(const std::filesystem::path& path);

// The bytes of an HTK parameter file holding parameters. Throws
// facework::Error when sample_period_100ns <= 0, the kind has _C or _K (we
// write neither compression nor CRC) or a 16-bit base kind, a frame has more
// than 8191 values (sampSize is int16) or there are more than 2^31 - 1
// frames, or a sample is not finite or overflows float32 (naming the frame
// and value index). Samples are rounded to the nearest float32.
std::string FormatHtkParameters(const HtkParameters& parameters);

// Writes FormatHtkParameters(parameters) to path atomically (see
// WriteFileAtomically): on any error the target is left as it was.
void WriteHtkParameters(const HtkParameters& parameters, const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_HMM_HTK_PARAM_IO_H_
