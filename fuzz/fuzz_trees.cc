// libFuzzer target: the state-tying tree reader (trees.inf, HTS's layout).
// It must answer with trees or a facework::Error.
#include "fuzz/fuzz_common.h"
#include "hmm/decision_tree_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  try {
    ParseStateTyingTrees(fuzz::Bytes(data, size), "fuzz.inf");
  } catch (const Error&) {
  }
  return 0;
}
