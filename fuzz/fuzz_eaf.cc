// libFuzzer target: ParseEaf. A document it accepts is written again when
// EAF can hold it (interpolated times may fall between milliseconds, so
// FormatEaf may refuse it with an Error) and must then read back.
#include "fuzz/fuzz_common.h"
#include "segmentation/eaf_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  TierDocument doc;
  try {
    doc = ParseEaf(fuzz::Bytes(data, size), "fuzz.eaf");
  } catch (const Error&) {
    return 0;
  }
  std::string text;
  try {
    text = FormatEaf(doc);
  } catch (const Error&) {
    return 0;
  }
  ParseEaf(text, "back.eaf");  // an Error here is a bug: it escapes and aborts
  return 0;
}
