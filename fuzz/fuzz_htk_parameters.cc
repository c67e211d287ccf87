// libFuzzer target: the HTK parameter file reader. A file it accepts must
// write and read back to the same frames, period and kind (less _K: the
// reader skips a CRC, the writer writes none, as htk_param_io.h says).
#include <cmath>

#include "fuzz/fuzz_common.h"
#include "hmm/htk_param_io.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  using namespace facework;
  HtkParameters parameters;
  try {
    parameters = ParseHtkParameters(fuzz::Bytes(data, size), "fuzz.htk");
  } catch (const Error&) {
    return 0;
  }
  parameters.parm_kind &= static_cast<uint16_t>(~kHtkQualK);
  const HtkParameters back = ParseHtkParameters(FormatHtkParameters(parameters), "back.htk");
  if (back.sample_period_100ns != parameters.sample_period_100ns || back.parm_kind != parameters.parm_kind ||
      back.samples.rows() != parameters.samples.rows() || back.samples.cols() != parameters.samples.cols()) {
    fuzz::Fail("HTK parameters write/read changed the header");
  }
  for (Eigen::Index i = 0; i < parameters.samples.size(); ++i) {
    const double a = parameters.samples.data()[i], b = back.samples.data()[i];
    if (!(a == b || (std::isnan(a) && std::isnan(b)))) fuzz::Fail("HTK parameters write/read changed the frames");
  }
  return 0;
}
