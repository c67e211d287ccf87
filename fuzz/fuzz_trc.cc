// libFuzzer target: the TRC reader on arbitrary text. It must answer with a
// consistent MarkerSet (Check() throws InternalError, which stops the fuzzer)
// or a facework::Error.
#include "capture/trc_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  try {
    ParseTrc(fuzz::Bytes(data, size), "fuzz.trc").Check();
  } catch (const Error&) {
  }
  return 0;
}
