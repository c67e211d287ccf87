#include "samples/face_params.h"

namespace facework {

const std::array<std::string, kNumFaceParams>& FaceParamNames() {
  static const std::array<std::string, kNumFaceParams> names = {
      "jaw_open", "jaw_advance", "lip_rounding", "upper_lip", "lower_lip", "throat", "smile"};
  return names;
}

std::vector<std::string> SpeechParamNames() {
  return std::vector<std::string>(FaceParamNames().begin(),
                                  FaceParamNames().begin() + kNumSpeechParams);
}

}  // namespace facework
