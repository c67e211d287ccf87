#ifndef FACEWORK_CORE_STRINGS_H_
#define FACEWORK_CORE_STRINGS_H_

#include <charconv>
#include <sstream>
#include <system_error>
#include <string>
#include <string_view>
#include <vector>

namespace facework {

// Concatenates the streamed form of every argument: StrCat("fps=", 100.0).
template <typename... Args>
std::string StrCat(const Args&... args) {
  std::ostringstream out;
  out.precision(10);
  (out << ... << args);
  return out.str();
}

// Joins the elements of a container with a separator.
template <typename Container>
std::string Join(const Container& items, std::string_view separator) {
  std::ostringstream out;
  bool first = true;
  for (const auto& item : items) {
    if (!first) out << separator;
    out << item;
    first = false;
  }
  return out.str();
}

// Removes leading and trailing ASCII white space.
std::string_view Trim(std::string_view text);

// Splits on a single character; keeps empty fields ("a,,b" gives 3 fields).
std::vector<std::string> Split(std::string_view text, char separator);

// Quotes a string for a message: "name" with control characters escaped, and
// cut to max_chars with an ellipsis so one bad value cannot flood a message.
std::string Quote(std::string_view text, size_t max_chars = 60);

// Reads all of text, less surrounding spaces and a leading '+', as a number
// (double or integer); false if anything is left over or out of range.
template <typename T>
bool ParseNumber(std::string_view text, T* value) {
  text = Trim(text);
  if (text.empty()) return false;
  if (text.front() == '+') text.remove_prefix(1);
  const char* end = text.data() + text.size();
  const auto result = std::from_chars(text.data(), end, *value);
  return result.ec == std::errc() && result.ptr == end;
}

// Formats a double with the shortest representation that reads back exactly.
std::string FormatDouble(double value);

}  // namespace facework

#endif  // FACEWORK_CORE_STRINGS_H_
