#include "segmentation/text_decoding.h"

#include <cstdint>
#include <cstdio>

#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

std::string Hex(uint32_t value, int digits) {
  char buffer[16];
  std::snprintf(buffer, sizeof(buffer), "0x%0*x", digits, static_cast<unsigned>(value));
  return buffer;
}

// Length of the well-formed UTF-8 sequence at text[pos], or 0 if it is not
// one (RFC 3629: no overlong forms, no surrogates, nothing above U+10FFFF).
size_t Utf8SequenceLength(std::string_view text, size_t pos) {
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(text[i]); };
  const unsigned char b0 = byte(pos);
  if (b0 < 0x80) return 1;
  size_t length = 0;
  unsigned char lo = 0x80;
  unsigned char hi = 0xBF;
  if (b0 >= 0xC2 && b0 <= 0xDF) {
    length = 2;
  } else if (b0 >= 0xE0 && b0 <= 0xEF) {
    length = 3;
    if (b0 == 0xE0) lo = 0xA0;  // overlong
    if (b0 == 0xED) hi = 0x9F;  // surrogates D800..DFFF
  } else if (b0 >= 0xF0 && b0 <= 0xF4) {
    length = 4;
    if (b0 == 0xF0) lo = 0x90;  // overlong
    if (b0 == 0xF4) hi = 0x8F;  // above U+10FFFF
  } else {
    return 0;
  }
  if (pos + length > text.size()) return 0;
  for (size_t i = 1; i < length; ++i) {
    const unsigned char b = byte(pos + i);
    const unsigned char min = i == 1 ? lo : 0x80;
    const unsigned char max = i == 1 ? hi : 0xBF;
    if (b < min || b > max) return 0;
  }
  return length;
}

void AppendUtf8(uint32_t code_point, std::string* out) {
  if (code_point < 0x80) {
    out->push_back(static_cast<char>(code_point));
  } else if (code_point < 0x800) {
    out->push_back(static_cast<char>(0xC0 | (code_point >> 6)));
    out->push_back(static_cast<char>(0x80 | (code_point & 0x3F)));
  } else if (code_point < 0x10000) {
    out->push_back(static_cast<char>(0xE0 | (code_point >> 12)));
    out->push_back(static_cast<char>(0x80 | ((code_point >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (code_point & 0x3F)));
  } else {
    out->push_back(static_cast<char>(0xF0 | (code_point >> 18)));
    out->push_back(static_cast<char>(0x80 | ((code_point >> 12) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | ((code_point >> 6) & 0x3F)));
    out->push_back(static_cast<char>(0x80 | (code_point & 0x3F)));
  }
}

// Appends UTF-8 text while normalising line endings and counting lines, and
// rejects NUL; both decoders feed it one character at a time.
class LineWriter {
 public:
  LineWriter(const std::string& name, std::string* out) : name_(name), out_(out) {}

  int line() const { return line_; }

  [[noreturn]] void Fail(const std::string& expected, const std::string& got) const {
    throw Error(StrCat(name_, ":", line_, ": expected ", expected, ", got ", got));
  }

  // Appends one code point, given by its UTF-8 bytes.
  void Append(uint32_t code_point, std::string_view utf8) {
    if (code_point == 0) Fail("text", "a NUL character (UTF-16 without a byte-order mark?)");
    if (code_point == '\r') {
      out_->push_back('\n');
      ++line_;
      after_cr_ = true;
      return;
    }
    if (code_point == '\n') {
      if (!after_cr_) {
        out_->push_back('\n');
        ++line_;
      }
      after_cr_ = false;
      return;
    }
    after_cr_ = false;
    out_->append(utf8);
  }

 private:
  const std::string& name_;
  std::string* out_;
  int line_ = 1;
  bool after_cr_ = false;
};

std::string DecodeUtf8(std::string_view bytes, const std::string& name) {
  std::string out;
  out.reserve(bytes.size());
  LineWriter writer(name, &out);
  size_t pos = 0;
  while (pos < bytes.size()) {
    const size_t length = Utf8SequenceLength(bytes, pos);
    if (length == 0) {
      writer.Fail("valid UTF-8",
                  StrCat("byte ", Hex(static_cast<unsigned char>(bytes[pos]), 2),
                         " (is the file in another encoding? save it as UTF-8)"));
    }
    const uint32_t c = length == 1 ? static_cast<unsigned char>(bytes[pos]) : 0x80;
    writer.Append(c, bytes.substr(pos, length));
    pos += length;
  }
  return out;
}

std::string DecodeUtf16(std::string_view bytes, bool big_endian, const std::string& name) {
  std::string out;
  out.reserve(bytes.size());
  LineWriter writer(name, &out);
  const auto unit = [&](size_t i) -> uint32_t {
    const auto b0 = static_cast<unsigned char>(bytes[i]);
    const auto b1 = static_cast<unsigned char>(bytes[i + 1]);
    return big_endian ? (uint32_t{b0} << 8 | b1) : (uint32_t{b1} << 8 | b0);
  };
  size_t pos = 0;
  std::string utf8;
  while (pos < bytes.size()) {
    if (pos + 1 >= bytes.size()) {
      writer.Fail("an even number of bytes in UTF-16 text", "a stray last byte");
    }
    uint32_t c = unit(pos);
    pos += 2;
    if (c >= 0xDC00 && c <= 0xDFFF) {
      writer.Fail("valid UTF-16", StrCat("a low surrogate ", Hex(c, 4), " without a high one"));
    }
    if (c >= 0xD800 && c <= 0xDBFF) {
      if (pos + 1 >= bytes.size()) {
        writer.Fail("a low surrogate after " + Hex(c, 4), "end of file");
      }
      const uint32_t low = unit(pos);
      if (low < 0xDC00 || low > 0xDFFF) {
        writer.Fail("a low surrogate after " + Hex(c, 4), Hex(low, 4));
      }
      pos += 2;
      c = 0x10000 + ((c - 0xD800) << 10) + (low - 0xDC00);
    }
    utf8.clear();
    AppendUtf8(c, &utf8);
    writer.Append(c, utf8);
  }
  return out;
}

bool StartsWith(std::string_view text, std::string_view prefix) {
  return text.substr(0, prefix.size()) == prefix;
}

}  // namespace

std::string DecodeTextFile(std::string_view bytes, const std::string& name_for_errors) {
  if (StartsWith(bytes, "\xEF\xBB\xBF")) return DecodeUtf8(bytes.substr(3), name_for_errors);
  if (StartsWith(bytes, "\xFE\xFF")) return DecodeUtf16(bytes.substr(2), true, name_for_errors);
  if (StartsWith(bytes, "\xFF\xFE")) return DecodeUtf16(bytes.substr(2), false, name_for_errors);
  return DecodeUtf8(bytes, name_for_errors);
}

bool IsValidUtf8(std::string_view text) {
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t length = Utf8SequenceLength(text, pos);
    if (length == 0) return false;
    pos += length;
  }
  return true;
}

}  // namespace facework
