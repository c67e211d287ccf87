#ifndef FACEWORK_SEGMENTATION_TEXT_DECODING_H_
#define FACEWORK_SEGMENTATION_TEXT_DECODING_H_

#include <string>
#include <string_view>

namespace facework {

// Decodes the bytes of a text file (a TextGrid, an HTK label file) into UTF-8
// with LF line endings, so that parsers see one encoding and one line break.
//
// Encodings, chosen by the byte-order mark as Praat does:
//   EF BB BF  UTF-8 (the mark is dropped);
//   FE FF     UTF-16 big-endian (what Praat writes for non-ASCII text);
//   FF FE     UTF-16 little-endian;
//   no mark   UTF-8 (plain ASCII is UTF-8).
// UTF-16 surrogate pairs are combined into one code point. Line endings CRLF
// and lone CR become LF. A line number counts every LF, CRLF or lone CR.
//
// Throws facework::Error "<name_for_errors>:<line>: expected ..., got ..."
// for: invalid UTF-8 (bad lead or continuation bytes, overlong forms,
// surrogates, code points above U+10FFFF, a truncated sequence), an odd number
// of UTF-16 bytes, unpaired UTF-16 surrogates, and NUL characters (which no
// text format here allows; a NUL usually means UTF-16 without a mark).
std::string DecodeTextFile(std::string_view bytes, const std::string& name_for_errors);

// True if text is well-formed UTF-8 (the same rules as DecodeTextFile, but
// NUL is allowed).
bool IsValidUtf8(std::string_view text);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_TEXT_DECODING_H_
