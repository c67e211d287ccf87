#include "core/error.h"

#include <filesystem>

namespace facework::internal {

void ThrowCheckFailure(const char* file, int line, const char* condition,
                       const std::string& message) {
  const std::string base = std::filesystem::path(file).filename().string();
  throw InternalError(StrCat("internal check failed at ", base, ":", line, ": ", condition,
                             message.empty() ? "" : " ", message));
}

}  // namespace facework::internal
