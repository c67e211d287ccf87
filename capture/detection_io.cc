#include "capture/detection_io.h"

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/byte_io.h"
#include "core/error.h"
#include "core/strings.h"

namespace fs = std::filesystem;

namespace facework {
namespace {

constexpr char kMagic[8] = {'F', 'W', 'D', 'E', 'T', 1, 0, 0};

constexpr size_t kHeaderBytes = sizeof(kMagic) + 4;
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

// Rewrites the centres of a .fdet file's records in place, frame by frame.
void CorrectCentresInPlace(const fs::path& temp, const fs::path& target,
                           const std::function<Eigen::Vector2d(const BeadDetection&)>& correct_centre) {
  std::fstream io(temp, std::ios::binary | std::ios::in | std::ios::out);
  if (!io) throw Error(StrCat(target.string(), ": cannot reopen its temporary file to correct the centres"));
  std::vector<char> block;
  std::streamoff at = static_cast<std::streamoff>(kHeaderBytes);
  char head[12];
  while (io.seekg(at) && io.read(head, sizeof(head))) {
    const uint32_t count = Get<uint32_t>(head + 8);
    block.resize(count * kRecordBytes);
    const std::streamoff records = at + static_cast<std::streamoff>(sizeof(head));
    if (!io.read(block.data(), static_cast<std::streamsize>(block.size()))) break;
    for (uint32_t i = 0; i < count; ++i) {
      char* r = block.data() + i * kRecordBytes;
      BeadDetection d;
      d.centre_px = Eigen::Vector2d(Get<double>(r), Get<double>(r + 8));
      d.colour = Get<int32_t>(r + 16);
      d.area_px = Get<float>(r + 20);
      d.roundness = Get<float>(r + 24);
      d.confidence = Get<float>(r + 28);
      const Eigen::Vector2d p = correct_centre(d);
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

}  // namespace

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
    if (frame < 0 || (!out.frames.empty() && frame <= out.frames.back())) {
      throw Error(StrCat(path.string(), ": byte ", record, ": frame ", frame, " after frame ",
                         out.frames.empty() ? -1 : out.frames.back(), "; expected increasing frame indices"));
    }
    const uint32_t count = in.Read<uint32_t>("a detection count");
    if (static_cast<uint64_t>(count) * kRecordBytes > bytes.size() - in.pos()) {
      throw Error(StrCat(path.string(), ": byte ", record, ": frame ", frame, " claims ", count,
                         " detections; the file ends before them"));
    }
    std::vector<BeadDetection> list(count);
    for (BeadDetection& d : list) {
      const size_t at = in.pos();
      d.centre_px.x() = in.Read<double>("u");
      d.centre_px.y() = in.Read<double>("v");
      d.colour = in.Read<int32_t>("a colour");
      d.area_px = in.Read<float>("an area");
      d.roundness = in.Read<float>("a roundness");
      d.confidence = in.Read<float>("a confidence");
      if (!d.centre_px.allFinite()) {
        throw Error(StrCat(path.string(), ": byte ", at, ": frame ", frame, ": a detection at a non-finite position"));
      }
      if (d.colour < 0 || d.colour >= out.num_colours) {
        throw Error(StrCat(path.string(), ": byte ", at, ": frame ", frame, ": colour ", d.colour,
                           "; expected 0..", out.num_colours - 1));
      }
    }
    out.frames.push_back(frame);
    out.detections.push_back(std::move(list));
  }
  return out;
}

}  // namespace facework
