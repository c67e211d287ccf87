// libFuzzer target: the HTK label readers (one level and all levels). A
// multi-level transcription they accept must write and read back equal.
#include "fuzz/fuzz_common.h"
#include "segmentation/htk_label_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  try {
    ParseHtkLabel(fuzz::Bytes(data, size), "t", "fuzz.lab");
  } catch (const Error&) {
  }
  TierDocument doc;
  try {
    doc = ParseHtkLabelLevels(fuzz::Bytes(data, size), {}, "fuzz.lab");
  } catch (const Error&) {
    return 0;
  }
  if (ParseHtkLabelLevels(FormatHtkTranscription(doc), {}, "back.lab") != doc) {
    fuzz::Fail("HTK label write/read changed the document");
  }
  return 0;
}
