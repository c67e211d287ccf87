// libFuzzer target: ParseMlf. Transcriptions it accepts must write and read
// back equal.
#include "fuzz/fuzz_common.h"
#include "segmentation/mlf_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  std::vector<MlfEntry> entries;
  try {
    entries = ParseMlf(fuzz::Bytes(data, size), "fuzz.mlf");
  } catch (const Error&) {
    return 0;
  }
  if (ParseMlf(FormatMlf(entries), "back.mlf") != entries) fuzz::Fail("MLF write/read changed the entries");
  return 0;
}
