#ifndef FACEWORK_CORE_ATOMIC_FILE_H_
#define FACEWORK_CORE_ATOMIC_FILE_H_

#include <filesystem>
#include <string_view>

namespace facework {

// Writes a file so that readers see either the old file or the complete new
// one, never half of it: data goes to a hidden temporary file beside the
// target, which Commit() flushes to disk and renames over the target. If the
// object is destroyed without Commit() (an exception, a cancelled job), the
// temporary file is removed and the target is untouched.
//
// The temporary name keeps the target's extension, so writers that choose a
// format by extension (OpenCV's imwrite and VideoWriter) can write it directly.
class AtomicFile {
 public:
  explicit AtomicFile(std::filesystem::path target);
  ~AtomicFile();
  AtomicFile(const AtomicFile&) = delete;
  AtomicFile& operator=(const AtomicFile&) = delete;

  const std::filesystem::path& target() const { return target_; }
  const std::filesystem::path& temp_path() const { return temp_path_; }

  // Flushes the temporary file to disk (unless `durable` is false: then a
  // crash of the program still leaves the old file or the new one, but a
  // power cut may not; for the thousands of frames of an image sequence) and
  // renames it over the target. Throws facework::Error naming the target if
  // it cannot.
  void Commit(bool durable = true);

 private:
  std::filesystem::path target_;
  std::filesystem::path temp_path_;
  bool committed_ = false;
};

// Writes contents to path atomically (see AtomicFile), creating the parent
// folder if needed. Throws facework::Error naming the path on failure.
void WriteFileAtomically(const std::filesystem::path& path, std::string_view contents);

// Creates a folder and its parents if missing; facework::Error naming it if
// it cannot.
void CreateFolders(const std::filesystem::path& folder);

// Reads a whole file. Throws facework::Error naming the path if it cannot.
std::string ReadFile(const std::filesystem::path& path);

}  // namespace facework

#endif  // FACEWORK_CORE_ATOMIC_FILE_H_
