// libFuzzer target: ParseTextGrid. A document it accepts must format and
// read back, and the second reading must equal the first (padding happens
// once).
#include "fuzz/fuzz_common.h"
#include "segmentation/textgrid_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  TierDocument doc;
  try {
    doc = ParseTextGrid(fuzz::Bytes(data, size), "fuzz.TextGrid");
  } catch (const Error&) {
    return 0;
  }
  for (const TextGridFormat format : {TextGridFormat::kLong, TextGridFormat::kShort}) {
    const TierDocument once = ParseTextGrid(FormatTextGrid(doc, format), "once");
    const TierDocument twice = ParseTextGrid(FormatTextGrid(once, format), "twice");
    if (once != twice) fuzz::Fail("TextGrid write/read is not idempotent");
  }
  return 0;
}
