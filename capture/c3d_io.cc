#include "capture/c3d_io.h"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/parallel.h"
#include "core/strings.h"

// C3D layout, in 512-byte blocks counted from 1: block 1 is the header,
// whose byte 0 points to the first parameter block and byte 1 is the check
// byte 0x50; the parameter section starts with 4 bytes whose fourth is the
// processor type (84 Intel: little-endian IEEE, 85 DEC: little-endian
// integers and VAX F-floats, 86 MIPS/SGI: big-endian IEEE), then a chain of
// group and parameter records; the data section (POINT:DATA_START) holds one
// record per frame: for every point X, Y, Z and a residual word, then the
// frame's analog samples. A positive POINT:SCALE means 16-bit integers
// (coordinate = stored value x SCALE), a negative one 32-bit floats (stored
// in the file's units). The residual word is a 16-bit integer (for float
// files: a float holding it): negative = the point is invalid; otherwise the
// high byte is the camera mask (bit i: camera i + 1 saw it; 7 cameras, since
// bit 15 is the sign) and the low byte the residual in units of |SCALE|; a
// residual of 0 means the point was not measured but interpolated or
// filtered (what Vicon writes for gap-filled samples).

namespace facework {
namespace fs = std::filesystem;
namespace {

constexpr size_t kBlockBytes = 512;
constexpr uint8_t kCheckByte = 0x50;
constexpr uint8_t kProcessorIntel = 84;
constexpr uint8_t kProcessorDec = 85;
constexpr uint8_t kProcessorMips = 86;
// Labels per LABELS/LABELS2/... parameter: a dimension is one byte.
constexpr size_t kMaxStringsPerParameter = 255;
// Readers disagree on whether the next-parameter pointer is signed; keep
// every record we write below 32768 bytes so that both read it.
constexpr size_t kMaxRecordBytes = 32767;
constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

// The shortest decimal that rounds to a float, as a double: a rate stored as
// 59.94f reads back as 59.94.
double ShortestDouble(float value) {
  char buffer[32];
  const auto written = std::to_chars(buffer, buffer + sizeof(buffer), value);
  double result = value;
  std::from_chars(buffer, written.ptr, result);
  return result;
}

// VAX F_floating (the DEC processor type): two little-endian 16-bit words,
// the first holding the sign (bit 15), an 8-bit exponent with bias 128 (bits
// 14-7) and the top 7 fraction bits, the second the low 16 fraction bits.
// The value is 0.1fff... (binary, hidden leading 1) x 2^(exponent - 128), so
// (2^23 + fraction) x 2^(exponent - 152), exact in a double. Exponent 0 is a
// true zero, or with the sign set a "reserved operand" (NaN here).
double DecodeVaxFloat(uint16_t high_word, uint16_t low_word) {
  const bool negative = (high_word & 0x8000u) != 0;
  const int exponent = (high_word >> 7) & 0xff;
  const uint32_t fraction = (static_cast<uint32_t>(high_word & 0x7fu) << 16) | low_word;
  if (exponent == 0) return negative ? kNaN : 0.0;
  const double magnitude = std::ldexp(static_cast<double>(0x800000u | fraction), exponent - 152);
  return negative ? -magnitude : magnitude;
}

std::string Upper(std::string_view text) {
  std::string out(text);
  for (char& c : out) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return out;
}

std::string Hex(unsigned value) {
  static const char kDigits[] = "0123456789abcdef";
  std::string out = "0x";
  out += kDigits[(value >> 4) & 0xf];
  out += kDigits[value & 0xf];
  return out;
}

// Bounds-checked reads of the file's bytes in its number format. Every
// failure is a facework::Error naming the file.
class C3dBytes {
 public:
  C3dBytes(const std::string& data, const fs::path& path) : data_(data), path_(path) {}

  void set_processor(uint8_t processor) { processor_ = processor; }
  uint8_t processor() const { return processor_; }
  size_t size() const { return data_.size(); }

  [[noreturn]] void Fail(const std::string& message) const { throw Error(StrCat(path_.string(), ": ", message)); }
  // Throws unless [offset, offset + n) lies in the file.
  void Need(size_t offset, size_t n, const std::string& what) const {
    if (offset > data_.size() || data_.size() - offset < n) {
      Fail(StrCat("truncated: expected ", what, " at byte ", offset, ", the file has ", data_.size(), " bytes"));
    }
  }

  uint8_t U8(size_t offset, const char* what) const {
    Need(offset, 1, what);
    return static_cast<uint8_t>(data_[offset]);
  }
  int8_t I8(size_t offset, const char* what) const { return static_cast<int8_t>(U8(offset, what)); }
  uint16_t U16(size_t offset, const char* what) const {
    Need(offset, 2, what);
    const auto b0 = static_cast<uint16_t>(static_cast<uint8_t>(data_[offset]));
    const auto b1 = static_cast<uint16_t>(static_cast<uint8_t>(data_[offset + 1]));
    return processor_ == kProcessorMips ? static_cast<uint16_t>((b0 << 8) | b1) : static_cast<uint16_t>((b1 << 8) | b0);
  }
  int16_t I16(size_t offset, const char* what) const { return static_cast<int16_t>(U16(offset, what)); }
  // A 32-bit float in the file's format, widened exactly to a double.
  double Float(size_t offset, const char* what) const {
    Need(offset, 4, what);
    if (processor_ == kProcessorDec) {
      return DecodeVaxFloat(U16(offset, what), U16(offset + 2, what));
    }
    uint32_t bits = 0;
    for (int i = 0; i < 4; ++i) {
      const auto byte = static_cast<uint32_t>(static_cast<uint8_t>(data_[offset + i]));
      bits |= processor_ == kProcessorMips ? byte << (8 * (3 - i)) : byte << (8 * i);
    }
    float value;
    std::memcpy(&value, &bits, sizeof(value));
    return value;
  }
  std::string String(size_t offset, size_t n, const char* what) const {
    Need(offset, n, what);
    return data_.substr(offset, n);
  }

 private:
  const std::string& data_;
  const fs::path& path_;
  uint8_t processor_ = kProcessorIntel;
};

// One parameter record: its data stay in the file and are decoded on demand.
struct Parameter {
  std::string group;  // upper case
  std::string name;   // upper case
  int group_id = 0;
  int type = 0;  // -1 char, 1 byte, 2 int16, 4 float
  std::vector<int> dims;
  size_t record_offset = 0;
  size_t data_offset = 0;

  std::string FullName() const { return group + ":" + name; }
  int64_t Count() const {
    int64_t count = 1;
    for (const int d : dims) count *= d;
    return count;
  }
};

class ParameterSection {
 public:
  ParameterSection(const C3dBytes& bytes, size_t begin, size_t end) : bytes_(bytes) { Parse(begin, end); }

  const Parameter* Find(const std::string& group, const std::string& name) const {
    const auto it = index_.find(group + ":" + name);
    return it == index_.end() ? nullptr : &parameters_[it->second];
  }

  // Element `index` of a numeric parameter as an integer; 16-bit values are
  // read unsigned when `is_unsigned` (counts and block numbers that grew past
  // 32767 over the years), floats are rounded.
  int64_t Integer(const Parameter& p, int64_t index, bool is_unsigned) const {
    CheckIndex(p, index);
    switch (p.type) {
      case 1:
        return bytes_.U8(p.data_offset + static_cast<size_t>(index), "a parameter byte");
      case 2: {
        const size_t offset = p.data_offset + 2 * static_cast<size_t>(index);
        return is_unsigned ? int64_t{bytes_.U16(offset, "a parameter integer")}
                           : int64_t{bytes_.I16(offset, "a parameter integer")};
      }
      case 4: {
        const double value = bytes_.Float(p.data_offset + 4 * static_cast<size_t>(index), "a parameter float");
        if (!std::isfinite(value) || std::fabs(value) > 1e15) {
          bytes_.Fail(StrCat(p.FullName(), ": expected an integer value, got ", value));
        }
        return std::llround(value);
      }
      default:
        bytes_.Fail(
            StrCat(p.FullName(), " (record at byte ", p.record_offset, "): expected a number, got character data"));
    }
  }

  // Element `index` of a numeric parameter as a real number.
  double Real(const Parameter& p, int64_t index) const {
    CheckIndex(p, index);
    switch (p.type) {
      case 1:
        return bytes_.U8(p.data_offset + static_cast<size_t>(index), "a parameter byte");
      case 2:
        return bytes_.I16(p.data_offset + 2 * static_cast<size_t>(index), "a parameter integer");
      case 4:
        return bytes_.Float(p.data_offset + 4 * static_cast<size_t>(index), "a parameter float");
      default:
        bytes_.Fail(
            StrCat(p.FullName(), " (record at byte ", p.record_offset, "): expected a number, got character data"));
    }
  }

  // A character parameter as strings: dims [length, count...]; one string for
  // one dimension, one character for none. Trailing and leading blanks and
  // NULs are removed.
  std::vector<std::string> Strings(const Parameter& p) const {
    if (p.type != -1) {
      bytes_.Fail(
          StrCat(p.FullName(), " (record at byte ", p.record_offset, "): expected character data, got type ", p.type));
    }
    size_t length = 1;
    int64_t count = 1;
    if (!p.dims.empty()) {
      length = static_cast<size_t>(p.dims[0]);
      for (size_t d = 1; d < p.dims.size(); ++d) count *= p.dims[d];
    }
    // Strings of length 0 take no bytes, so the data size does not bound
    // their count; no list we read needs more than 65535 entries.
    if (length == 0) count = std::min<int64_t>(count, 65536);
    std::vector<std::string> strings;
    strings.reserve(static_cast<size_t>(count));
    for (int64_t i = 0; i < count; ++i) {
      std::string text = bytes_.String(p.data_offset + static_cast<size_t>(i) * length, length, "parameter text");
      const size_t first = text.find_first_not_of(std::string(" \t\r\n\0", 5));
      const size_t last = text.find_last_not_of(std::string(" \t\r\n\0", 5));
      strings.push_back(first == std::string::npos ? std::string() : text.substr(first, last - first + 1));
    }
    return strings;
  }

 private:
  void CheckIndex(const Parameter& p, int64_t index) const {
    if (index < 0 || index >= p.Count()) {
      bytes_.Fail(StrCat(p.FullName(), " (record at byte ", p.record_offset, "): expected at least ", index + 1,
                         " values, it has ", p.Count()));
    }
  }

  // Walks the chain of group and parameter records in [begin, end). A record
  // must lie inside the section; a name length or group id of 0, a
  // next-pointer of 0 or one past the section ends the chain. The pointer is
  // read unsigned, so every step moves forward and the walk ends.
  void Parse(size_t begin, size_t end) {
    std::map<int, std::string> group_names;
    size_t pos = begin;
    const auto need = [&](size_t offset, size_t n, const std::string& what) {
      if (offset > end || end - offset < n) {
        bytes_.Fail(StrCat("parameter section: the ", what, " of the record at byte ", pos,
                           " runs past the end of the parameter section (byte ", end, ")"));
      }
    };
    while (pos < end && end - pos >= 2) {
      const int name_length = std::abs(int{bytes_.I8(pos, "a parameter name length")});
      const int id = bytes_.I8(pos + 1, "a parameter group id");
      if (name_length == 0 || id == 0) break;
      need(pos + 2, static_cast<size_t>(name_length) + 2, "name");
      const std::string name = Upper(bytes_.String(pos + 2, static_cast<size_t>(name_length), "a parameter name"));
      const size_t pointer_offset = pos + 2 + static_cast<size_t>(name_length);
      const uint16_t next = bytes_.U16(pointer_offset, "a next-parameter pointer");
      if (id < 0) {
        group_names.emplace(-id, name);
      } else {
        Parameter p;
        p.name = name;
        p.group_id = id;
        p.record_offset = pos;
        need(pointer_offset + 2, 2, "type and dimension count");
        p.type = bytes_.I8(pointer_offset + 2, "a parameter type");
        const int num_dims = bytes_.U8(pointer_offset + 3, "a parameter dimension count");
        if (p.type != -1 && p.type != 1 && p.type != 2 && p.type != 4) {
          bytes_.Fail(StrCat("parameter ", Quote(name), " (record at byte ", pos, "): unknown data type ", p.type,
                             ", expected -1 (char), 1 (byte), 2 (int16) or 4 (float)"));
        }
        if (num_dims > 7) {
          bytes_.Fail(StrCat("parameter ", Quote(name), " (record at byte ", pos, "): ", num_dims,
                             " dimensions, expected at most 7"));
        }
        need(pointer_offset + 4, static_cast<size_t>(num_dims), "dimensions");
        for (int d = 0; d < num_dims; ++d) {
          p.dims.push_back(bytes_.U8(pointer_offset + 4 + static_cast<size_t>(d), "a parameter dimension"));
        }
        p.data_offset = pointer_offset + 4 + static_cast<size_t>(num_dims);
        // At most 255^7 elements of 4 bytes: fits in 64 bits.
        const uint64_t data_bytes = static_cast<uint64_t>(std::abs(p.type)) * static_cast<uint64_t>(p.Count());
        need(p.data_offset, data_bytes, "data");
        parameters_.push_back(std::move(p));
      }
      if (next == 0) break;
      pos = pointer_offset + next;
    }
    for (Parameter& p : parameters_) {
      const auto it = group_names.find(p.group_id);
      p.group = it == group_names.end() ? StrCat("#", p.group_id) : it->second;
    }
    for (size_t i = 0; i < parameters_.size(); ++i) index_.emplace(parameters_[i].FullName(), i);
  }

  const C3dBytes& bytes_;
  std::vector<Parameter> parameters_;
  std::map<std::string, size_t> index_;
};

// Concatenates <name>, <name>2, <name>3, ... of a group (POINT:LABELS2 and so
// on continue a list past 255 entries).
std::vector<std::string> ContinuedStrings(const ParameterSection& params, const std::string& group,
                                          const std::string& name) {
  std::vector<std::string> all;
  for (int i = 1;; ++i) {
    const Parameter* p = params.Find(group, i == 1 ? name : StrCat(name, i));
    if (p == nullptr) break;
    const std::vector<std::string> part = params.Strings(*p);
    all.insert(all.end(), part.begin(), part.end());
  }
  return all;
}

// Metres per unit of POINT:UNITS.
std::optional<double> MetresPerUnit(std::string units) {
  for (char& c : units) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  if (units.empty() || units == "mm") return 1e-3;
  if (units == "cm") return 1e-2;
  if (units == "dm") return 1e-1;
  if (units == "m") return 1.0;
  return std::nullopt;
}

// Unique, non-empty labels: "" -> "point<N>", repeats get "~2", "~3", ...
std::vector<std::string> UniqueLabels(std::vector<std::string> labels) {
  std::map<std::string, int> seen;
  for (size_t i = 0; i < labels.size(); ++i) {
    if (labels[i].empty()) labels[i] = StrCat("point", i + 1);
  }
  for (const std::string& label : labels) seen.emplace(label, 0);
  for (std::string& label : labels) {
    int& uses = seen[label];
    if (++uses == 1) continue;
    std::string candidate;
    int suffix = uses;
    do {
      candidate = StrCat(label, "~", suffix++);
    } while (seen.count(candidate) != 0);
    seen.emplace(candidate, 1);
    label = candidate;
  }
  return labels;
}

// ---- writing ----

class ByteWriter {
 public:
  void U8(uint8_t value) { out_.push_back(static_cast<char>(value)); }
  void I8(int8_t value) { U8(static_cast<uint8_t>(value)); }
  void U16(uint16_t value) {
    U8(static_cast<uint8_t>(value & 0xff));
    U8(static_cast<uint8_t>(value >> 8));
  }
  void I16(int16_t value) { U16(static_cast<uint16_t>(value)); }
  void Float(float value) {
    uint32_t bits;
    std::memcpy(&bits, &value, sizeof(bits));
    for (int i = 0; i < 4; ++i) U8(static_cast<uint8_t>((bits >> (8 * i)) & 0xff));
  }
  void Bytes(const std::string& text) { out_ += text; }
  void PadToBlock() { out_.resize((out_.size() + kBlockBytes - 1) / kBlockBytes * kBlockBytes, '\0'); }
  std::string& str() { return out_; }

 private:
  std::string out_;
};

// A parameter value to write: its type, dimensions and encoded data.
struct ParameterValue {
  std::string name;
  bool locked = false;
  int8_t type = 2;
  std::vector<int> dims;
  std::string data;  // little-endian
  std::string description;
};

ParameterValue IntParameter(const std::string& name, std::vector<int> values, const std::string& description,
                            bool locked = false) {
  ParameterValue p{name, locked, 2, {}, {}, description};
  if (values.size() != 1) p.dims = {static_cast<int>(values.size())};
  ByteWriter w;
  for (const int v : values) w.U16(static_cast<uint16_t>(v));
  p.data = w.str();
  return p;
}

ParameterValue FloatParameter(const std::string& name, float value, const std::string& description,
                              bool locked = false) {
  ParameterValue p{name, locked, 4, {}, {}, description};
  ByteWriter w;
  w.Float(value);
  p.data = w.str();
  return p;
}

// Character data holding one string: dims [length].
ParameterValue StringParameter(const std::string& name, const std::string& value, const std::string& description) {
  ParameterValue p{name, false, -1, {static_cast<int>(std::max<size_t>(value.size(), 1))}, value, description};
  if (value.empty()) p.data = " ";
  return p;
}

// Splits a list into <name>, <name>2, ... of at most 255 entries and
// kMaxRecordBytes each, all padded to one width. An empty list is one
// parameter of dims [1, 0].
std::vector<ParameterValue> ContinuedStringParameters(const std::string& name, const std::vector<std::string>& values,
                                                      const std::string& description) {
  size_t length = 1;
  for (const std::string& v : values) length = std::max(length, v.size());
  const size_t per_parameter = std::min(kMaxStringsPerParameter, (kMaxRecordBytes - 300) / length);
  std::vector<ParameterValue> parameters;
  size_t begin = 0;
  do {
    const size_t end = std::min(values.size(), begin + per_parameter);
    ParameterValue p{parameters.empty() ? name : StrCat(name, parameters.size() + 1), false, -1, {}, {}, description};
    p.dims = {static_cast<int>(length), static_cast<int>(end - begin)};
    for (size_t i = begin; i < end; ++i) p.data += values[i] + std::string(length - values[i].size(), ' ');
    parameters.push_back(std::move(p));
    begin = end;
  } while (begin < values.size());
  return parameters;
}

struct GroupValue {
  std::string name;
  int id = 0;
  std::string description;
  std::vector<ParameterValue> parameters;
};

// The parameter section: the 4-byte header, then every group followed by its
// parameters; each record's pointer gives the distance from the pointer to
// the next record, the last record's is 0. Padded to whole blocks.
std::string EncodeParameterSection(const std::vector<GroupValue>& groups, uint8_t num_blocks) {
  ByteWriter w;
  w.U8(0x01);
  w.U8(kCheckByte);
  w.U8(num_blocks);
  w.U8(kProcessorIntel);
  size_t total_records = 0;
  for (const GroupValue& g : groups) total_records += 1 + g.parameters.size();
  size_t written = 0;
  for (const GroupValue& g : groups) {
    ++written;
    w.I8(static_cast<int8_t>(g.name.size()));
    w.I8(static_cast<int8_t>(-g.id));
    w.Bytes(g.name);
    w.U16(written == total_records ? 0 : static_cast<uint16_t>(2 + 1 + g.description.size()));
    w.U8(static_cast<uint8_t>(g.description.size()));
    w.Bytes(g.description);
    for (const ParameterValue& p : g.parameters) {
      ++written;
      const int name_length = static_cast<int>(p.name.size());
      w.I8(static_cast<int8_t>(p.locked ? -name_length : name_length));
      w.I8(static_cast<int8_t>(g.id));
      w.Bytes(p.name);
      const size_t rest = 2 + 1 + 1 + p.dims.size() + p.data.size() + 1 + p.description.size();
      FACEWORK_CHECK_LE(rest, kMaxRecordBytes);
      w.U16(written == total_records ? 0 : static_cast<uint16_t>(rest));
      w.I8(p.type);
      w.U8(static_cast<uint8_t>(p.dims.size()));
      for (const int d : p.dims) w.U8(static_cast<uint8_t>(d));
      w.Bytes(p.data);
      w.U8(static_cast<uint8_t>(p.description.size()));
      w.Bytes(p.description);
    }
  }
  w.PadToBlock();
  return w.str();
}

}  // namespace

void C3dWriteOptions::Check() const {
  if (!(point_scale_mm == 0 || (point_scale_mm >= 1e-6 && point_scale_mm <= 1e6))) {
    throw Error(
        StrCat("C3D write options: point_scale_mm must be 0 (automatic) or in [1e-6, 1e6], got ", point_scale_mm));
  }
}

MarkerSet ReadC3d(const fs::path& path, const C3dReadOptions& options) {
  return ParseC3d(ReadFile(path), path, options);
}

MarkerSet ParseC3d(const std::string& data, const fs::path& path, const C3dReadOptions& options) {
  options.Check();
  C3dBytes bytes(data, path);
  if (data.size() < kBlockBytes) {
    bytes.Fail(StrCat("truncated: ", data.size(), " bytes, a C3D file starts with a 512-byte header"));
  }

  // Header word 1: parameter block and check byte, read as bytes since the
  // number format is only known from the parameter section.
  const uint8_t check = bytes.U8(1, "the check byte");
  if (check != kCheckByte) {
    bytes.Fail(StrCat("byte 1: expected the C3D check byte 0x50, got ", Hex(check), " (not a C3D file?)"));
  }
  const uint8_t parameter_block = bytes.U8(0, "the parameter block pointer");
  if (parameter_block < 2) {
    bytes.Fail(
        StrCat("byte 0: parameter block pointer is ", int{parameter_block}, ", expected >= 2 (block 1 is the header)"));
  }
  const size_t parameter_start = (parameter_block - size_t{1}) * kBlockBytes;
  if (parameter_start + 4 > data.size()) {
    bytes.Fail(StrCat("byte 0: parameter block pointer ", int{parameter_block}, " (byte ", parameter_start,
                      ") is beyond the end of the file (", data.size(), " bytes)"));
  }
  const uint8_t processor = bytes.U8(parameter_start + 3, "the processor type");
  if (processor != kProcessorIntel && processor != kProcessorDec && processor != kProcessorMips) {
    bytes.Fail(StrCat("byte ", parameter_start + 3, " (parameter header): unknown processor type ", int{processor},
                      ", expected 84 (Intel), 85 (DEC) or 86 (MIPS/SGI)"));
  }
  bytes.set_processor(processor);

  const uint16_t header_points = bytes.U16(2, "header word 2");
  const uint16_t header_analog_per_frame = bytes.U16(4, "header word 3");
  const uint16_t header_first_frame = bytes.U16(6, "header word 4");
  const uint16_t header_last_frame = bytes.U16(8, "header word 5");
  const double header_scale = bytes.Float(12, "header words 7-8");
  const uint16_t header_data_start = bytes.U16(16, "header word 9");
  const uint16_t header_samples_per_frame = bytes.U16(18, "header word 10");
  const double header_rate = bytes.Float(20, "header words 11-12");

  // The data start checks come first: a bad pointer is the clearer message.
  if (header_data_start <= parameter_block) {
    bytes.Fail(StrCat("header word 9: data start block ", header_data_start,
                      " is not after the parameter section (block ", int{parameter_block}, ")"));
  }
  const size_t data_start = (header_data_start - size_t{1}) * kBlockBytes;
  if (data_start > data.size()) {
    bytes.Fail(StrCat("header word 9: data start block ", header_data_start, " (byte ", data_start,
                      ") is beyond the end of the file (", data.size(), " bytes)"));
  }

  // The parameters end where the data start (the block count in the
  // parameter header is sometimes stale).
  const ParameterSection params(bytes, parameter_start + 4, data_start);

  // Points.
  int64_t num_points = header_points;
  if (const Parameter* p = params.Find("POINT", "USED")) {
    const int64_t used = params.Integer(*p, 0, true);
    if (used != header_points) {
      bytes.Fail(StrCat("inconsistent point counts: header word 2 says ", header_points, ", POINT:USED says ", used));
    }
    num_points = used;
  }
  double scale = header_scale;
  if (const Parameter* p = params.Find("POINT", "SCALE")) {
    scale = params.Real(*p, 0);
    if (std::isfinite(header_scale) && (scale < 0) != (header_scale < 0)) {
      bytes.Fail(StrCat("header words 7-8 (scale ", header_scale, ") and POINT:SCALE (", scale,
                        ") disagree on integer vs float data"));
    }
  }
  if (!std::isfinite(scale) || scale == 0) {
    bytes.Fail(StrCat("POINT:SCALE: expected a finite non-zero scale, got ", scale));
  }
  const bool is_float = scale < 0;
  double rate = header_rate;
  if (const Parameter* p = params.Find("POINT", "RATE")) rate = params.Real(*p, 0);
  if (!std::isfinite(rate) || rate <= 0) bytes.Fail(StrCat("POINT:RATE: expected a rate > 0 Hz, got ", rate));
  rate = ShortestDouble(static_cast<float>(rate));
  if (const Parameter* p = params.Find("POINT", "DATA_START")) {
    const int64_t block = params.Integer(*p, 0, true);
    if (block != header_data_start) {
      bytes.Fail(StrCat("header word 9 says data start block ", header_data_start, ", POINT:DATA_START says ", block));
    }
  }
  double metres_per_unit = 1e-3;
  if (const Parameter* p = params.Find("POINT", "UNITS")) {
    const std::vector<std::string> units = params.Strings(*p);
    const std::string unit = units.empty() ? std::string() : units[0];
    const std::optional<double> factor = MetresPerUnit(unit);
    if (!factor) bytes.Fail(StrCat("POINT:UNITS: unknown units ", Quote(unit), ", expected mm, cm, dm or m"));
    metres_per_unit = *factor;
  }

  // Analog samples interleaved after each frame's points.
  int64_t analog_per_frame = header_analog_per_frame;
  if (const Parameter* p = params.Find("ANALOG", "USED")) {
    const int64_t channels = params.Integer(*p, 0, true);
    int64_t samples_per_frame = header_samples_per_frame;
    if (const Parameter* r = params.Find("ANALOG", "RATE"); r != nullptr && channels > 0) {
      const double ratio = params.Real(*r, 0) / rate;
      if (std::isfinite(ratio) && ratio >= 0.5 && ratio < 65536 && std::fabs(ratio - std::round(ratio)) < 1e-3) {
        samples_per_frame = std::llround(ratio);
      }
    }
    if (channels * samples_per_frame != header_analog_per_frame) {
      bytes.Fail(StrCat("inconsistent analog sample counts: header word 3 says ", header_analog_per_frame,
                        " per frame, ANALOG:USED x (ANALOG:RATE / POINT:RATE) gives ", channels, " x ",
                        samples_per_frame));
    }
  }

  // Frames (c3d.org, "Reading the frame count").
  const Parameter* trial_start = params.Find("TRIAL", "ACTUAL_START_FIELD");
  const Parameter* trial_end = params.Find("TRIAL", "ACTUAL_END_FIELD");
  const auto trial_field = [&](const Parameter* p) {
    return params.Integer(*p, 0, true) + 65536 * params.Integer(*p, 1, true);
  };
  int64_t num_frames = 0;
  if (const Parameter* p = params.Find("POINT", "FRAMES")) {
    num_frames = params.Integer(*p, 0, true);
    if (num_frames == 65535) {
      if (trial_start != nullptr && trial_end != nullptr) {
        num_frames = trial_field(trial_end) - trial_field(trial_start) + 1;
      } else if (const Parameter* long_frames = params.Find("POINT", "LONG_FRAMES")) {
        num_frames = params.Integer(*long_frames, 0, false);
      }
    }
  } else {
    num_frames = header_last_frame >= header_first_frame ? header_last_frame - header_first_frame + 1 : 0;
  }
  if (num_frames < 0 || num_frames > int64_t{0xffffffff}) {
    bytes.Fail(StrCat("POINT:FRAMES: expected a frame count in [0, 2^32), got ", num_frames));
  }
  int64_t first_frame = std::max<int64_t>(header_first_frame, 1);
  if (header_first_frame == 65535 && trial_start != nullptr) first_frame = trial_field(trial_start);

  // The data must hold every frame; checked before anything is allocated.
  const size_t word_bytes = is_float ? 4 : 2;
  const uint64_t frame_bytes =
      (4 * static_cast<uint64_t>(num_points) + static_cast<uint64_t>(analog_per_frame)) * word_bytes;
  const uint64_t available = data.size() - data_start;
  if (frame_bytes > 0 && static_cast<uint64_t>(num_frames) > available / frame_bytes) {
    const uint64_t complete = available / frame_bytes;
    if (!options.allow_truncated_data) {
      bytes.Fail(StrCat("truncated data: the data section (from byte ", data_start, ") holds ", complete,
                        " complete frames of ", frame_bytes, " bytes, expected ", num_frames));
    }
    num_frames = static_cast<int64_t>(complete);
  }

  // Labels and descriptions.
  std::vector<std::string> labels = ContinuedStrings(params, "POINT", "LABELS");
  if (static_cast<int64_t>(labels.size()) < num_points) {
    bytes.Fail(StrCat(params.Find("POINT", "LABELS") == nullptr ? "missing POINT:LABELS" : "POINT:LABELS", ": ",
                      labels.size(), " labels for ", num_points, " points, expected one per point"));
  }
  labels.resize(static_cast<size_t>(num_points));
  labels = UniqueLabels(std::move(labels));
  std::vector<std::string> descriptions = ContinuedStrings(params, "POINT", "DESCRIPTIONS");
  descriptions.resize(static_cast<size_t>(num_points));

  MarkerSet set = MakeMarkerSet(labels, TimeBase(rate, static_cast<double>(first_frame - 1) / rate), num_frames);
  set.descriptions = descriptions;
  set.first_frame = first_frame;
  const double residual_metres = std::fabs(scale) * metres_per_unit;
  const double coordinate_metres = (is_float ? 1.0 : scale) * metres_per_unit;
  for (int64_t f = 0; f < num_frames && num_points > 0; ++f) {
    const size_t frame_offset = data_start + static_cast<size_t>(f) * static_cast<size_t>(frame_bytes);
    for (int m = 0; m < num_points; ++m) {
      const size_t offset = frame_offset + static_cast<size_t>(m) * 4 * word_bytes;
      Eigen::Vector3d position;
      int64_t word = -1;
      if (is_float) {
        for (int a = 0; a < 3; ++a) position[a] = bytes.Float(offset + 4 * a, "a point coordinate");
        const double stored = bytes.Float(offset + 12, "a point residual");
        if (stored >= 0 && stored <= 65535) word = std::lround(stored);
      } else {
        for (int a = 0; a < 3; ++a) position[a] = bytes.I16(offset + 2 * a, "a point coordinate");
        word = bytes.I16(offset + 6, "a point residual");
      }
      position *= coordinate_metres;
      if (word < 0 || !position.allFinite()) continue;  // MakeMarkerSet starts as gaps
      const int64_t residual = word & 0xff;
      const auto cameras = static_cast<uint32_t>((word >> 8) & 0xff);
      if (residual == 0 && options.zero_residual_is_filled) {
        set.SetFilled(f, m, position);
      } else {
        set.SetMeasured(f, m, position, static_cast<double>(residual) * residual_metres, cameras);
      }
    }
  }
  return set;
}

void WriteC3d(const MarkerSet& set, const fs::path& path, const C3dWriteOptions& options, int threads,
              JobControl& job) {
  options.Check();
  set.Check();
  const auto fail = [&](const std::string& message) { throw Error(StrCat(path.string(), ": ", message)); };
  const int num_markers = set.num_markers();
  const int64_t num_frames = set.num_frames();
  if (num_markers > 65535) fail(StrCat(num_markers, " markers, a C3D file holds at most 65535"));
  if (set.first_frame < 1) fail(StrCat("first_frame is ", set.first_frame, ", C3D frames count from 1"));
  const int64_t last_frame = set.first_frame + num_frames - 1;
  if (last_frame > int64_t{0xffffffff}) fail(StrCat("last frame ", last_frame, " does not fit in 32 bits"));
  for (int m = 0; m < num_markers; ++m) {
    if (set.labels[m].size() > 255) fail(StrCat("label ", Quote(set.labels[m]), " is longer than 255 bytes"));
    if (set.descriptions[m].size() > 255) {
      fail(StrCat("the description of ", Quote(set.labels[m]), " is longer than 255 bytes"));
    }
  }

  // The scale: residual resolution, and what an integer conversion needs.
  double scale_mm = options.point_scale_mm;
  if (scale_mm == 0) {
    double max_coordinate_mm = 0;
    double max_residual_mm = 0;
    for (int64_t f = 0; f < num_frames; ++f) {
      for (int m = 0; m < num_markers; ++m) {
        if (!set.IsValid(f, m)) continue;
        max_coordinate_mm = std::max(max_coordinate_mm, 1e3 * set.Position(f, m).cwiseAbs().maxCoeff());
        if (!set.IsFilled(f, m) && std::isfinite(set.residual_m(f, m))) {
          max_residual_mm = std::max(max_residual_mm, 1e3 * set.residual_m(f, m));
        }
      }
    }
    scale_mm = std::max(max_coordinate_mm / 32000.0, max_residual_mm / 255.0);
    if (!(scale_mm > 0) || !std::isfinite(scale_mm)) scale_mm = 0.1;
  }
  const float scale = static_cast<float>(scale_mm);
  if (!std::isfinite(scale)) fail("coordinates or residuals too large for 32-bit floats in mm");
  const auto rate = static_cast<float>(set.positions.time_base().rate_hz());
  if (!(rate > 0) || !std::isfinite(rate)) {
    fail(StrCat("the rate ", set.positions.time_base().rate_hz(), " Hz does not fit in a 32-bit float"));
  }

  const auto saturate16 = [](int64_t value) { return static_cast<int>(std::min<int64_t>(value, 65535)); };
  const auto field = [](int64_t frame) {
    return std::vector<int>{static_cast<int>(frame & 0xffff), static_cast<int>((frame >> 16) & 0xffff)};
  };
  // Parameter groups; DATA_START is filled in once the section size is known.
  std::vector<GroupValue> groups(4);
  groups[0] = {"POINT", 1, "3-D point parameters", {}};
  std::vector<ParameterValue>& point = groups[0].parameters;
  point.push_back(IntParameter("USED", {num_markers}, "Number of points", true));
  point.push_back(FloatParameter("SCALE", -scale, "3-D scale factor (float data)", true));
  point.push_back(FloatParameter("RATE", rate, "3-D sample rate (Hz)", true));
  point.push_back(IntParameter("DATA_START", {0}, "First block of 3-D and analog data", true));
  point.push_back(IntParameter("FRAMES", {saturate16(num_frames)}, "Number of frames", true));
  if (num_frames >= 65535) {
    point.push_back(FloatParameter("LONG_FRAMES", static_cast<float>(num_frames), "Number of frames"));
  }
  const size_t data_start_index = 3;
  for (ParameterValue& p : ContinuedStringParameters("LABELS", set.labels, "Point labels")) {
    point.push_back(std::move(p));
  }
  for (ParameterValue& p : ContinuedStringParameters("DESCRIPTIONS", set.descriptions, "Point descriptions")) {
    point.push_back(std::move(p));
  }
  point.push_back(StringParameter("UNITS", "mm", "3-D units"));
  groups[1] = {"ANALOG", 2, "Analog data parameters", {}};
  groups[1].parameters.push_back(IntParameter("USED", {0}, "Number of analog channels", true));
  groups[1].parameters.push_back(FloatParameter("RATE", rate, "Analog sample rate (Hz)", true));
  groups[2] = {"TRIAL", 3, "Trial frame range", {}};
  groups[2].parameters.push_back(IntParameter("ACTUAL_START_FIELD", field(set.first_frame), "First frame"));
  groups[2].parameters.push_back(IntParameter("ACTUAL_END_FIELD", field(last_frame), "Last frame"));
  groups[3] = {"MANUFACTURER", 4, "Software that wrote the file", {}};
  groups[3].parameters.push_back(StringParameter("COMPANY", "facework", ""));
  groups[3].parameters.push_back(StringParameter("SOFTWARE", "facework", ""));

  const size_t section_bytes = EncodeParameterSection(groups, 0).size();
  const size_t num_blocks = section_bytes / kBlockBytes;
  if (num_blocks > 255) {
    fail(StrCat("the labels and descriptions need ", num_blocks,
                " parameter blocks, a C3D parameter section holds at most 255"));
  }
  const size_t data_block = 2 + num_blocks;  // block 1 is the header, parameters from block 2
  if (data_block > 65535) fail("the parameter section is too large for header word 9");
  ByteWriter data_start_value;
  data_start_value.U16(static_cast<uint16_t>(data_block));
  point[data_start_index].data = data_start_value.str();

  ByteWriter out;
  out.U8(2);
  out.U8(kCheckByte);
  out.U16(static_cast<uint16_t>(num_markers));
  out.U16(0);  // analog samples per frame, all channels
  out.U16(static_cast<uint16_t>(saturate16(set.first_frame)));
  out.U16(static_cast<uint16_t>(saturate16(std::max<int64_t>(last_frame, 0))));
  out.U16(0);  // maximum interpolation gap
  out.Float(-scale);
  out.U16(static_cast<uint16_t>(data_block));
  out.U16(0);  // analog samples per frame and channel
  out.Float(rate);
  out.str().resize(kBlockBytes, '\0');
  // Word 150: the key 0x3039 announcing 4-character header event labels;
  // word 151: no events.
  out.str()[298] = 0x39;
  out.str()[299] = 0x30;
  out.Bytes(EncodeParameterSection(groups, static_cast<uint8_t>(num_blocks)));
  FACEWORK_CHECK_EQ(out.str().size(), (data_block - 1) * kBlockBytes);

  job.Begin(StrCat("writing ", path.filename().string()), num_frames);
  AppendInParallel(
      num_frames, threads, job,
      [&](int64_t f, std::string* bytes) {
        ByteWriter frame;
        for (int m = 0; m < num_markers; ++m) {
          if (!set.IsValid(f, m)) {
            for (int a = 0; a < 3; ++a) frame.Float(0.0f);
            frame.Float(-1.0f);
            continue;
          }
          const Eigen::Vector3d position_mm = 1e3 * set.Position(f, m);
          for (int a = 0; a < 3; ++a) frame.Float(static_cast<float>(position_mm[a]));
          if (set.IsFilled(f, m)) {
            frame.Float(0.0f);
            continue;
          }
          const double residual_mm = 1e3 * set.residual_m(f, m);
          int64_t residual = 1;
          if (std::isfinite(residual_mm)) {
            residual = std::clamp<int64_t>(std::llround(std::min(residual_mm / scale, 1e6)), 1, 255);
          }
          const int64_t cameras = set.camera_mask(f, m) & 0x7fu;
          frame.Float(static_cast<float>((cameras << 8) | residual));
        }
        *bytes += frame.str();
      },
      &out.str());
  out.PadToBlock();
  WriteFileAtomically(path, out.str());
}

}  // namespace facework
