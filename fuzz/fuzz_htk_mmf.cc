// libFuzzer target: the HTK MMF reader. A model set it accepts must write,
// and what it writes must read back (Format throws facework::Error only for
// sets it cannot express, which an accepted MMF never is).
#include <string>

#include "fuzz/fuzz_common.h"
#include "hmm/htk_mmf_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  HmmModelSet set;
  try {
    set = ParseHtkMmf(fuzz::Bytes(data, size), "fuzz.mmf");
  } catch (const Error&) {
    return 0;
  }
  std::string text;
  try {
    text = FormatHtkMmf(set);
    ParseHtkMmf(text, "back.mmf");
  } catch (const Error& e) {
    std::fprintf(stderr, "%s\n", e.what());
    fuzz::Fail("an accepted MMF did not write and read back");
  }
  return 0;
}
