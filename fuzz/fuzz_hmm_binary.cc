// libFuzzer target: the binary model-set reader (models.fwhmm). A set it
// accepts must pass HmmModelSet::Check() (which it runs) and write back.
#include <string>

#include "fuzz/fuzz_common.h"
#include "hmm/hmm_binary_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  HmmModelSet set;
  try {
    set = ParseHmmModelSetBinary(std::string(fuzz::Bytes(data, size)), "fuzz.fwhmm");
  } catch (const Error&) {
    return 0;
  }
  try {
    ParseHmmModelSetBinary(FormatHmmModelSetBinary(set), "back.fwhmm");
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    fuzz::Fail("an accepted binary model set did not write and read back");
  }
  return 0;
}
