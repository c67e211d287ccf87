// libFuzzer target: ParseTiersCsv. A document it accepts must write and read
// back equal (after a first round, which drops empty tiers).
#include "fuzz/fuzz_common.h"
#include "segmentation/tier_csv_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  TierDocument doc;
  try {
    doc = ParseTiersCsv(fuzz::Bytes(data, size), "fuzz.csv");
  } catch (const Error&) {
    return 0;
  }
  const TierDocument once = ParseTiersCsv(FormatTiersCsv(doc), "once.csv");
  if (ParseTiersCsv(FormatTiersCsv(once), "twice.csv") != once) fuzz::Fail("CSV write/read changed the document");
  return 0;
}
