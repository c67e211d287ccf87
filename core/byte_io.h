#ifndef FACEWORK_CORE_BYTE_IO_H_
#define FACEWORK_CORE_BYTE_IO_H_

// Fixed-size records of facework's binary files (.ftraj, .fdet, .fwhmm):
// values in the machine's byte order, which is checked to be little-endian,
// so the files are little-endian everywhere they are written or read.

#include <cstdint>
#include <cstring>
#include <filesystem>
#include <string>
#include <type_traits>

#include "core/error.h"
#include "core/strings.h"

namespace facework {

static_assert(__BYTE_ORDER__ == __ORDER_LITTLE_ENDIAN__, "facework's binary files assume a little-endian machine");

// Appends the bytes of a trivially copyable value.
template <typename T>
void AppendBytes(std::string* out, T value) {
  static_assert(std::is_trivially_copyable_v<T>);
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out->append(bytes, sizeof(T));
}

// A u32 length, then the bytes.
inline void AppendString(std::string* out, const std::string& s) {
  AppendBytes<uint32_t>(out, static_cast<uint32_t>(s.size()));
  out->append(s);
}

// Reads values from a file's bytes in order; a read past the end throws
// facework::Error naming the file, the byte offset and what was expected.
class ByteReader {
 public:
  ByteReader(const std::string& data, const std::filesystem::path& path) : data_(data), path_(path) {}

  template <typename T>
  T Read(const char* what) {
    static_assert(std::is_trivially_copyable_v<T>);
    T value;
    std::memcpy(&value, Take(sizeof(T), what), sizeof(T));
    return value;
  }
  // n bytes, in place.
  const char* Take(size_t n, const char* what) {
    if (remaining() < n) throw Error(StrCat(path_.string(), ": byte ", pos_, ": truncated; expected ", what));
    const char* p = data_.data() + pos_;
    pos_ += n;
    return p;
  }
  // As AppendString writes it; a length beyond the file is an error.
  std::string ReadString(const char* what) {
    const size_t at = pos_;
    const auto length = Read<uint32_t>(what);
    if (length > remaining()) {
      throw Error(StrCat(path_.string(), ": byte ", at, ": ", what, " of ", length, " bytes exceeds the file"));
    }
    return std::string(Take(length, what), length);
  }
  size_t pos() const { return pos_; }
  size_t remaining() const { return data_.size() - pos_; }
  bool AtEnd() const { return pos_ == data_.size(); }
  const std::filesystem::path& path() const { return path_; }

 private:
  const std::string& data_;
  const std::filesystem::path& path_;
  size_t pos_ = 0;
};

}  // namespace facework

#endif  // FACEWORK_CORE_BYTE_IO_H_
