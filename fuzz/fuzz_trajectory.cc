// libFuzzer target: the trajectory readers (.ftraj binary and .csv) on the
// same bytes. Each must answer with a consistent trajectory (Check() throws
// InternalError when values and flags disagree, which stops the fuzzer) or a
// facework::Error.
#include <string>

#include "core/trajectory_io.h"
#include "fuzz/fuzz_common.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  const std::string bytes(fuzz::Bytes(data, size));
  try {
    ParseTrajectoryBinary(bytes, "fuzz.ftraj").Check();
  } catch (const Error&) {
  }
  try {
    ParseTrajectoryCsv(bytes, "fuzz.csv").Check();
  } catch (const Error&) {
  }
  return 0;
}
