#include "segmentation/phone_classes.h"

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"
#include "segmentation/located_json.h"
#include "segmentation/text_decoding.h"

namespace facework {

PhoneClassMap ParsePhoneClasses(std::string_view text, const std::string& name_for_errors) {
  const LocatedJson root = LocatedJson::Parse(DecodeTextFile(text, name_for_errors), name_for_errors);
  if (root.kind() != LocatedJson::Kind::kObject) root.Fail("a JSON object with a \"phones\" array");
  PhoneClassMap classes;
  for (const LocatedJson& phone : root.Member("phones").elements()) {
    if (phone.kind() != LocatedJson::Kind::kObject) phone.Fail("a phone object {\"symbol\": ..., \"class\": ...}");
    const LocatedJson& symbol = phone.Member("symbol");
    if (!classes.emplace(symbol.String(), phone.Member("class").String()).second) {
      symbol.Fail("each phone symbol once");
    }
  }
  return classes;
}

PhoneClassMap ReadPhoneClasses(const std::filesystem::path& path) {
  return ParsePhoneClasses(ReadFile(path), path.string());
}

}  // namespace facework
