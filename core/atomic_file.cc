#include "core/atomic_file.h"

#include <fcntl.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <cstring>
#include <fstream>
#include <sstream>

#include "core/error.h"

namespace facework {
namespace fs = std::filesystem;
namespace {

std::atomic<uint64_t> temp_counter{0};

// Flushes a file to disk; false if the system reports an error.
bool FsyncPath(const fs::path& path) {
  const int fd = ::open(path.c_str(), O_RDONLY);
  if (fd < 0) return false;
  const bool ok = ::fsync(fd) == 0;
  return ::close(fd) == 0 && ok;
}

}  // namespace

AtomicFile::AtomicFile(fs::path target) : target_(std::move(target)) {
  const fs::path parent = target_.has_parent_path() ? target_.parent_path() : fs::path(".");
  std::error_code ec;
  fs::create_directories(parent, ec);
  if (ec) {
    throw Error(StrCat(parent.string(), ": cannot create folder: ", ec.message()));
  }
  const std::string name = StrCat(".", target_.stem().string(), ".tmp", ::getpid(), "-",
                                  temp_counter++, target_.extension().string());
  temp_path_ = parent / name;
}

AtomicFile::~AtomicFile() {
  if (!committed_) {
    std::error_code ec;
    fs::remove(temp_path_, ec);
  }
}

void AtomicFile::Commit(bool durable) {
  FACEWORK_CHECK(!committed_);
  if (!fs::exists(temp_path_)) {
    throw Error(StrCat(target_.string(), ": nothing was written"));
  }
  if (durable && !FsyncPath(temp_path_)) {
    throw Error(StrCat(target_.string(), ": cannot flush the file to disk: ", std::strerror(errno)));
  }
  std::error_code ec;
  fs::rename(temp_path_, target_, ec);
  if (ec) {
    throw Error(StrCat(target_.string(), ": cannot replace file: ", ec.message()));
  }
  committed_ = true;
}

void WriteFileAtomically(const fs::path& path, std::string_view contents) {
  AtomicFile file(path);
  {
    std::ofstream out(file.temp_path(), std::ios::binary | std::ios::trunc);
    if (!out) {
      throw Error(StrCat(path.string(), ": cannot open for writing: ", std::strerror(errno)));
    }
    out.write(contents.data(), static_cast<std::streamsize>(contents.size()));
    out.flush();
    if (!out) throw Error(StrCat(path.string(), ": write failed (disk full?)"));
  }
  file.Commit();
}

void CreateFolders(const fs::path& folder) {
  std::error_code ec;
  fs::create_directories(folder, ec);
  if (ec) throw Error(StrCat(folder.string(), ": cannot create folder: ", ec.message()));
}

std::string ReadFile(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw Error(StrCat(path.string(), ": cannot open for reading: ",
                       fs::exists(path) ? std::strerror(errno) : "no such file"));
  }
  std::ostringstream buffer;
  buffer << in.rdbuf();
  if (in.bad()) throw Error(StrCat(path.string(), ": read failed"));
  return buffer.str();
}

}  // namespace facework
