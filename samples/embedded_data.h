#ifndef FACEWORK_SAMPLES_EMBEDDED_DATA_H_
#define FACEWORK_SAMPLES_EMBEDDED_DATA_H_

#include <string_view>

namespace facework {

// The contents of a file of samples/data/ compiled into the binary, so that
// the virtual speaker needs no install path: "canonical_face_model.obj",
// "french_speaker.json", "phasing.json". Throws facework::InternalError for
// any other name.
std::string_view EmbeddedFile(std::string_view name);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_EMBEDDED_DATA_H_
