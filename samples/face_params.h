#ifndef FACEWORK_SAMPLES_FACE_PARAMS_H_
#define FACEWORK_SAMPLES_FACE_PARAMS_H_

#include <array>
#include <string>
#include <vector>

#include <Eigen/Core>

namespace facework {

// The virtual speaker's hidden control parameters. The first six are the
// speech components the guided PCA of fitting/ must recover (Badin et al.
// 2002; the paper, section 3); the seventh, a smile, is a slow non-speech
// component. All are dimensionless; their effect in millimetres is given in
// virtual_face.h (e.g. jaw_open = 1 rotates the jaw by 5 degrees, about 9 mm
// at the lower incisors).
enum FaceParam : int {
  kJawOpen = 0,
  kJawAdvance,
  kLipRounding,  // protrusion with corners drawn in (> 0), spreading (< 0)
  kUpperLip,     // upper-lip raise
  kLowerLip,     // lower-lip raise relative to the jaw
  kThroat,       // larynx/hyoid height
  kSmile,
  kNumFaceParams
};
inline constexpr int kNumSpeechParams = 6;

using FaceParams = Eigen::Matrix<double, kNumFaceParams, 1>;

// "jaw_open", "jaw_advance", "lip_rounding", "upper_lip", "lower_lip",
// "throat", "smile": the channel names used in every trajectory file.
const std::array<std::string, kNumFaceParams>& FaceParamNames();
std::vector<std::string> SpeechParamNames();

}  // namespace facework

#endif  // FACEWORK_SAMPLES_FACE_PARAMS_H_
