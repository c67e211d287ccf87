#ifndef FACEWORK_TESTS_TEMP_PATH_H_
#define FACEWORK_TESTS_TEMP_PATH_H_

#include <unistd.h>

#include <filesystem>
#include <mutex>
#include <string>
#include <system_error>
#include <vector>

namespace facework {

// <temp>/facework_<name>_<pid>: a path for files of one test process (the
// process id keeps concurrent runs apart), removed with everything under it
// when the process exits, whether its tests passed or not, so that repeated
// runs leave nothing behind in the temporary folder. Nothing is created.
inline std::filesystem::path TempPath(const std::string& name) {
  namespace fs = std::filesystem;
  struct Registry {
    std::mutex mutex;
    std::vector<fs::path> paths;
    ~Registry() {
      for (const fs::path& p : paths) {
        std::error_code ignored;
        fs::remove_all(p, ignored);
      }
    }
  };
  static Registry registry;
  const fs::path path = fs::temp_directory_path() / ("facework_" + name + "_" + std::to_string(::getpid()));
  const std::lock_guard<std::mutex> lock(registry.mutex);
  registry.paths.push_back(path);
  return path;
}

}  // namespace facework

#endif  // FACEWORK_TESTS_TEMP_PATH_H_
