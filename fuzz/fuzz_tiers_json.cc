// libFuzzer target: ParseTiersJson and ParsePhoneClasses (both read JSON with
// LocatedJson). A tier document it accepts must write and read back equal.
#include "fuzz/fuzz_common.h"
#include "segmentation/phone_classes.h"
#include "segmentation/tier_json_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  try {
    ParsePhoneClasses(fuzz::Bytes(data, size), "fuzz.json");
  } catch (const Error&) {
  }
  TierDocument doc;
  try {
    doc = ParseTiersJson(fuzz::Bytes(data, size), "fuzz.json");
  } catch (const Error&) {
    return 0;
  }
  if (ParseTiersJson(FormatTiersJson(doc), "back.json") != doc) fuzz::Fail("JSON write/read changed the document");
  return 0;
}
