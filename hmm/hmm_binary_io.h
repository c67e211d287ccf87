#ifndef FACEWORK_HMM_HMM_BINARY_IO_H_
#define FACEWORK_HMM_HMM_BINARY_IO_H_

#include <filesystem>
#include <string>

#include "hmm/hmm_model.h"

namespace facework {

// A model set in one binary file (.fwhmm): exact (every double as stored in
// memory, unlike a text MMF's printed digits), compact and fast to load; the
// HTK text MMF (htk_mmf_io.h) stays the format for exchange with HTK/HTS.
// Little-endian (core/byte_io.h), in order:
//   "FWHMM\0\0\0" (8 bytes) | u32 version = 1
//   i32 vector_size | u32 S, S x i32 stream widths | u16 HTK parameter kind
//   u32 states, each: str name | vector_size x f64 mean | vector_size x f64 variance
//   u32 transitions, each: str name | u32 n | n x n f64, row-major
//   u32 models, each: str name | u32 N, N x i32 state index | i32 transition index
//                     | u32 D (0 or N), D x (f64 mean, f64 variance) durations [frames]
// (str: u32 length, then the bytes; pool names are written empty when the set
// has none). The file must end there.
// Writing is atomic; the set is checked first (HmmModelSet::Check).
void WriteHmmModelSetBinary(const HmmModelSet& set, const std::filesystem::path& path);
// The file's bytes.
std::string FormatHmmModelSetBinary(const HmmModelSet& set);

// Reads a file written by WriteHmmModelSetBinary. Errors (facework::Error)
// name the file, the byte offset and what was expected: a wrong magic or
// version, a truncation, sizes beyond the file, trailing bytes, and anything
// HmmModelSet::Check refuses.
HmmModelSet ReadHmmModelSetBinary(const std::filesystem::path& path);
// The same from bytes; `name` stands for the file in errors.
HmmModelSet ParseHmmModelSetBinary(const std::string& bytes, const std::string& name);

}  // namespace facework

#endif  // FACEWORK_HMM_HMM_BINARY_IO_H_
