#ifndef FACEWORK_SEGMENTATION_PHONE_CLASSES_H_
#define FACEWORK_SEGMENTATION_PHONE_CLASSES_H_

#include <filesystem>
#include <map>
#include <string>
#include <string_view>

namespace facework {

// A phone set's classes: phone label -> class name (e.g. "p" -> "bilabial").
using PhoneClassMap = std::map<std::string, std::string>;

// Reads the phone classes of a phone-set JSON file. The file is any JSON
// object with a "phones" array whose elements are objects with a "symbol"
// and a "class" string; every other member is ignored. The virtual
// speaker's file (samples/data/french_speaker.json, format
// "facework-virtual-speaker") is such a file, and so is the minimal
//   {"phones": [{"symbol": "p", "class": "bilabial"}, ...]}
// Throws facework::Error "<name>:<line>: expected ..., got ..." on a syntax
// error, a missing or mistyped member, or a symbol listed twice.
PhoneClassMap ParsePhoneClasses(std::string_view text, const std::string& name_for_errors);

// Reads and parses the file at path; errors start with path.string().
PhoneClassMap ReadPhoneClasses(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_SEGMENTATION_PHONE_CLASSES_H_
