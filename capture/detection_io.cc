#include "capture/detection_io.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <limits>
#include <utility>

#include "core/byte_io.h"
#include "core/error.h"
#include "core/strings.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

constexpr char kMagic[8] = {'F', 'W', 'D', 'E', 'T', 1, 0, 0};

constexpr size_t kHeaderBytes = sizeof(kMagic) + 4;
constexpr size_t kFrameHeadBytes = 8 + 4;            // a frame's index and detection count
constexpr size_t kRecordBytes = 2 * 8 + 4 + 3 * 4;  // one detection

template <typename T>
void Put(std::ostream& out, T value) {
  out.write(reinterpret_cast<const char*>(&value), sizeof(T));
}

template <typename T>
T Get(const char* bytes) {
  T value;
  std::memcpy(&value, bytes, sizeof(T));
  return value;
}

// One detection's record; the errors name the file, the byte and the frame.
BeadDetection DecodeDetection(const char* r, int num_colours, const fs::path& path, size_t at, int64_t frame) {
  BeadDetection d;
  d.centre_px = Eigen::Vector2d(Get<double>(r), Get<double>(r + 8));
  d.colour = Get<int32_t>(r + 16);
  d.area_px = Get<float>(r + 20);
  d.roundness = Get<float>(r + 24);
  d.confidence = Get<float>(r + 28);
  if (!d.centre_px.allFinite()) {
    throw Error(StrCat(path.string(), ": byte ", at, ": frame ", frame, ": a detection at a non-finite position"));
  }
  if (d.colour < 0 || d.colour >= num_colours) {
    throw Error(StrCat(path.string(), ": byte ", at, ": frame ", frame, ": colour ", d.colour, "; expected 0..",
                       num_colours - 1));
  }
  return d;
}

// Rewrites the centres of a .fdet file's records in place, frame by frame.
void CorrectCentresInPlace(const fs::path& temp, const fs::path& target,
                           const std::function<Eigen::Vector2d(const BeadDetection&)>& correct_centre) {
  std::fstream io(temp, std::ios::binary | std::ios::in | std::ios::out);
  if (!io) throw Error(StrCat(target.string(), ": cannot reopen its temporary file to correct the centres"));
  std::vector<char> block;
  std::streamoff at = static_cast<std::streamoff>(kHeaderBytes);
  char head[kFrameHeadBytes];
  while (io.seekg(at) && io.read(head, sizeof(head))) {
    const uint32_t count = Get<uint32_t>(head + 8);
    block.resize(count * kRecordBytes);
    const std::streamoff records = at + static_cast<std::streamoff>(sizeof(head));
    if (!io.read(block.data(), static_cast<std::streamsize>(block.size()))) break;
    for (uint32_t i = 0; i < count; ++i) {
      char* r = block.data() + i * kRecordBytes;
      const Eigen::Vector2d p = correct_centre(DecodeDetection(r, std::numeric_limits<int>::max(), target, 0, 0));
      std::memcpy(r, &p.x(), 8);
      std::memcpy(r + 8, &p.y(), 8);
    }
    io.seekp(records);
    io.write(block.data(), static_cast<std::streamsize>(block.size()));
    at = records + static_cast<std::streamoff>(block.size());
  }
  io.clear();
  io.seekg(0, std::ios::end);
  if (io.tellg() != at || !io) {
    throw Error(StrCat(target.string(), ": its temporary file ends inside a frame while correcting the centres"));
  }
}

// The frame order and the length of a frame's record, checked against what
// the file holds after it.
void CheckFrameRecord(const fs::path& path, size_t record, int64_t frame, int64_t previous, uint32_t count,
                      uint64_t bytes_left) {
  if (frame < 0 || frame <= previous) {
    throw Error(StrCat(path.string(), ": byte ", record, ": frame ", frame, " after frame ", previous,
                       "; expected increasing frame indices"));
  }
  if (static_cast<uint64_t>(count) * kRecordBytes > bytes_left) {
    throw Error(StrCat(path.string(), ": byte ", record, ": frame ", frame, " claims ", count,
                       " detections; the file ends before them"));
  }
}

// Reads exactly `size` bytes at `offset`; an error names `what` and where it
// begins (`what_at`) when the file ends before them.
void ReadAt(int fd, const fs::path& path, uint64_t offset, size_t size, char* out, const char* what,
            uint64_t what_at) {
  size_t done = 0;
  while (done < size) {
    const ssize_t n = ::pread(fd, out + done, size - done, static_cast<off_t>(offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) {
      throw Error(StrCat(path.string(), ": byte ", offset + done, ": cannot read (", std::strerror(errno), ")"));
    }
    if (n == 0) throw Error(StrCat(path.string(), ": byte ", what_at, ": truncated; expected ", what));
    done += static_cast<size_t>(n);
  }
}

}  // namespace

DetectionFile::DetectionFile(const fs::path& path) : path_(path) {
  fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd_ < 0) throw Error(StrCat(path.string(), ": cannot read (", std::strerror(errno), ")"));
  try {
    struct stat info;
    if (::fstat(fd_, &info) != 0) throw Error(StrCat(path.string(), ": cannot read its size"));
    const uint64_t size = static_cast<uint64_t>(info.st_size);
    char header[kHeaderBytes];
    if (size < kHeaderBytes || (ReadAt(fd_, path, 0, kHeaderBytes, header, "the header", 0),
                                std::memcmp(header, kMagic, sizeof(kMagic)) != 0)) {
      throw Error(StrCat(path.string(), ": byte 0: not a facework detection file (expected \"FWDET\" version 1)"));
    }
    num_colours_ = static_cast<int>(Get<uint32_t>(header + sizeof(kMagic)));
    for (uint64_t at = kHeaderBytes; at < size;) {
      char head[kFrameHeadBytes];
      const bool whole_index = at + 8 <= size;
      ReadAt(fd_, path, at, sizeof(head), head, whole_index ? "a detection count" : "a frame index",
             whole_index ? at + 8 : at);
      const int64_t frame = Get<int64_t>(head);
      const uint32_t count = Get<uint32_t>(head + 8);
      CheckFrameRecord(path, at, frame, frames_.empty() ? -1 : frames_.back(), count, size - at - sizeof(head));
      frames_.push_back(frame);
      offsets_.push_back(at + sizeof(head));
      counts_.push_back(count);
      at += sizeof(head) + static_cast<uint64_t>(count) * kRecordBytes;
    }
  } catch (...) {
    ::close(fd_);
    fd_ = -1;
    throw;
  }
}

DetectionFile::~DetectionFile() {
  if (fd_ >= 0) ::close(fd_);
}

DetectionFile::DetectionFile(DetectionFile&& other) noexcept
    : path_(std::move(other.path_)),
      fd_(std::exchange(other.fd_, -1)),
      num_colours_(other.num_colours_),
      frames_(std::move(other.frames_)),
      offsets_(std::move(other.offsets_)),
      counts_(std::move(other.counts_)) {}

bool DetectionFile::Read(int64_t frame, std::vector<BeadDetection>* out) const {
  out->clear();
  const auto it = std::lower_bound(frames_.begin(), frames_.end(), frame);
  if (it == frames_.end() || *it != frame) return false;
  const size_t i = static_cast<size_t>(it - frames_.begin());
  std::vector<char> bytes(counts_[i] * kRecordBytes);
  ReadAt(fd_, path_, offsets_[i], bytes.size(), bytes.data(), "a detection", offsets_[i]);
  out->reserve(counts_[i]);
  for (uint32_t k = 0; k < counts_[i]; ++k) {
    out->push_back(DecodeDetection(bytes.data() + k * kRecordBytes, num_colours_, path_, offsets_[i] + k * kRecordBytes,
                                   frame));
  }
  return true;
}

const std::vector<BeadDetection>* CameraDetections::Find(int64_t frame) const {
  const auto it = std::lower_bound(frames.begin(), frames.end(), frame);
  if (it == frames.end() || *it != frame) return nullptr;
  return &detections[it - frames.begin()];
}

DetectionWriter::DetectionWriter(const fs::path& path, int num_colours) : num_colours_(num_colours) {
  FACEWORK_CHECK_GE(num_colours, 0);
  if (path.has_parent_path()) CreateFolders(path.parent_path());
  file_ = std::make_unique<AtomicFile>(path);
  out_.open(file_->temp_path(), std::ios::binary | std::ios::trunc);
  if (!out_) throw Error(StrCat(path.string(), ": cannot write"));
  out_.write(kMagic, sizeof(kMagic));
  Put<uint32_t>(out_, static_cast<uint32_t>(num_colours));
}

void DetectionWriter::Add(int64_t frame, const std::vector<BeadDetection>& detections) {
  FACEWORK_CHECK(file_ != nullptr);
  FACEWORK_CHECK_GT(frame, last_frame_);
  last_frame_ = frame;
  Put<int64_t>(out_, frame);
  Put<uint32_t>(out_, static_cast<uint32_t>(detections.size()));
  for (const BeadDetection& d : detections) {
    FACEWORK_CHECK(d.colour >= 0 && d.colour < num_colours_);
    Put<double>(out_, d.centre_px.x());
    Put<double>(out_, d.centre_px.y());
    Put<int32_t>(out_, d.colour);
    Put<float>(out_, static_cast<float>(d.area_px));
    Put<float>(out_, static_cast<float>(d.roundness));
    Put<float>(out_, static_cast<float>(d.confidence));
  }
}

void DetectionWriter::Close(const std::function<Eigen::Vector2d(const BeadDetection&)>& correct_centre) {
  FACEWORK_CHECK(file_ != nullptr);
  out_.close();
  if (!out_) throw Error(StrCat(file_->target().string(), ": cannot write"));
  if (correct_centre) CorrectCentresInPlace(file_->temp_path(), file_->target(), correct_centre);
  file_->Commit(false);
  file_.reset();
}

CameraDetections ReadDetections(const fs::path& path) { return ParseDetections(ReadFile(path), path); }

CameraDetections ParseDetections(const std::string& bytes, const fs::path& path) {
  if (bytes.size() < sizeof(kMagic) || std::memcmp(bytes.data(), kMagic, sizeof(kMagic)) != 0) {
    throw Error(StrCat(path.string(), ": byte 0: not a facework detection file (expected \"FWDET\" version 1)"));
  }
  ByteReader in(bytes, path);
  for (size_t i = 0; i < sizeof(kMagic); ++i) in.Read<char>("the magic");
  CameraDetections out;
  out.num_colours = static_cast<int>(in.Read<uint32_t>("the number of colours"));
  while (!in.AtEnd()) {
    const size_t record = in.pos();
    const int64_t frame = in.Read<int64_t>("a frame index");
    const uint32_t count = in.Read<uint32_t>("a detection count");
    CheckFrameRecord(path, record, frame, out.frames.empty() ? -1 : out.frames.back(), count,
                     bytes.size() - in.pos());
    std::vector<BeadDetection> list;
    list.reserve(count);
    for (uint32_t k = 0; k < count; ++k) {
      const size_t at = in.pos();
      list.push_back(DecodeDetection(in.Take(kRecordBytes, "a detection"), out.num_colours, path, at, frame));
    }
    out.frames.push_back(frame);
    out.detections.push_back(std::move(list));
  }
  return out;
}

}  // namespace facework
