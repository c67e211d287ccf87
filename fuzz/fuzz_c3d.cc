// libFuzzer target: the C3D reader on arbitrary bytes. It must answer every
// input with a consistent MarkerSet (Check() throws InternalError, which
// stops the fuzzer) or a facework::Error: no out-of-bounds read, no unbounded
// loop or allocation (the run's -rss_limit_mb catches those).
#include <string>

#include "capture/c3d_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  try {
    ParseC3d(std::string(fuzz::Bytes(data, size)), "fuzz.c3d").Check();
  } catch (const Error&) {
  }
  return 0;
}
