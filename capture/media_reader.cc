#include "capture/media_reader.h"

#include <deque>
#include <mutex>
#include <utility>
#include <vector>

#include <opencv2/imgcodecs.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/strings.h"

namespace facework {
namespace {

// Whether the bytes of an image file end as a complete file of their format
// does: a JPEG (FF D8 ...) with its end-of-image marker FF D9 (encoders may
// pad a few bytes after it), a PNG with its IEND chunk. A truncated file
// would otherwise decode with its lost rows grey (libjpeg warns and goes
// on), a wrong frame rather than an error. Other formats are not checked.
bool EndsComplete(const std::string& bytes) {
  const auto tail_has = [&](const std::string& marker, size_t within) {
    const size_t from = bytes.size() > within ? bytes.size() - within : 0;
    return bytes.find(marker, from) != std::string::npos;
  };
  const auto byte = [&](size_t i) { return static_cast<unsigned char>(bytes[i]); };
  if (bytes.size() >= 2 && byte(0) == 0xFF && byte(1) == 0xD8) {
    return tail_has(std::string("\xFF\xD9", 2), 64);
  }
  if (bytes.size() >= 8 && bytes.compare(0, 8, "\x89PNG\r\n\x1A\n", 8) == 0) return tail_has("IEND", 16);
  return true;
}

// A cv::Mat allocator that keeps freed buffers for the next allocation of
// the same size (thread-safe). Decoding into a released Mat with this
// allocator reuses its buffer and still shows a failed decode as an empty Mat
// (cv::imdecode leaves a non-empty destination as it was when it cannot read
// the header). A reader releases a frame's buffer just before it decodes the
// next into it, so a few buffers per thread are enough: at most kKeptBuffers
// and kKeptBytes are kept (after tracking, the rest are freed).
class RecyclingAllocator final : public cv::MatAllocator {
 public:
  static constexpr size_t kKeptBuffers = 32;
  static constexpr size_t kKeptBytes = size_t{64} << 20;

  cv::UMatData* allocate(int dims, const int* sizes, int type, void* data0, size_t* step, cv::AccessFlag flags,
                         cv::UMatUsageFlags usage) const override {
    if (data0 != nullptr) return cv::Mat::getStdAllocator()->allocate(dims, sizes, type, data0, step, flags, usage);
    size_t total = CV_ELEM_SIZE(type);
    for (int i = dims - 1; i >= 0; --i) {
      if (step != nullptr) step[i] = total;
      total *= static_cast<size_t>(sizes[i]);
    }
    void* buffer = nullptr;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      for (size_t i = kept_.size(); i-- > 0;) {
        if (kept_[i].first == total) {
          buffer = kept_[i].second;
          kept_bytes_ -= total;
          kept_.erase(kept_.begin() + static_cast<std::ptrdiff_t>(i));
          break;
        }
      }
    }
    if (buffer == nullptr) buffer = cv::fastMalloc(total);
    cv::UMatData* u = new cv::UMatData(this);
    u->data = u->origdata = static_cast<uchar*>(buffer);
    u->size = total;
    return u;
  }
  bool allocate(cv::UMatData* u, cv::AccessFlag, cv::UMatUsageFlags) const override { return u != nullptr; }
  // The buffer freed last is the next one handed out (it is still in the
  // cache); beyond the limits the oldest kept buffer is freed instead.
  void deallocate(cv::UMatData* u) const override {
    if (u == nullptr) return;
    std::vector<void*> evicted;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      kept_.emplace_back(u->size, u->origdata);
      kept_bytes_ += u->size;
      while (kept_.size() > kKeptBuffers || kept_bytes_ > kKeptBytes) {
        evicted.push_back(kept_.front().second);
        kept_bytes_ -= kept_.front().first;
        kept_.pop_front();
      }
    }
    for (void* buffer : evicted) cv::fastFree(buffer);
    delete u;
  }

 private:
  mutable std::mutex mutex_;
  mutable std::deque<std::pair<size_t, void*>> kept_;  // oldest first
  mutable size_t kept_bytes_ = 0;
};

// Never destroyed: Mats may outlive static destruction.
RecyclingAllocator* FrameAllocator() {
  static RecyclingAllocator* const allocator = new RecyclingAllocator;
  return allocator;
}

}  // namespace

FrameReader::FrameReader(const Session& session, const MediaSource& source, const std::string& what,
                         int expected_width, int expected_height)
    : session_(session), source_(source), what_(what), width_(expected_width), height_(expected_height) {
  if (source.kind == MediaSource::Kind::kImageSequence) {
    num_frames_ = source.num_frames;
    return;
  }
  const std::string path = session.Resolve(source.path).string();
  video_ = std::make_unique<cv::VideoCapture>(path);
  if (!video_->isOpened()) {
    throw Error(StrCat(what, ": ", path, ": cannot open the video (corrupt, truncated or not a video OpenCV reads)"));
  }
  num_frames_ = static_cast<int64_t>(video_->get(cv::CAP_PROP_FRAME_COUNT));
  if (num_frames_ <= 0) {
    // The container does not say: count by reading, then reopen.
    cv::Mat frame;
    while (video_->read(frame)) ++num_frames_;
    video_ = std::make_unique<cv::VideoCapture>(path);
  }
  if (num_frames_ <= 0) throw Error(StrCat(what, ": ", path, ": the video holds no frames"));
}

std::string FrameReader::FrameName(int64_t index) const {
  if (source_.kind == MediaSource::Kind::kImageSequence) {
    return std::filesystem::path(source_.ImagePath(index)).stem().string();
  }
  return StrCat("frame ", index);
}

void FrameReader::CheckSize(const cv::Mat& frame, const std::string& where) const {
  if (width_ > 0 && (frame.cols != width_ || frame.rows != height_)) {
    throw Error(StrCat(what_, ": ", where, ": expected ", width_, "x", height_, " pixels as session.json says, got ",
                       frame.cols, "x", frame.rows));
  }
}

cv::Mat FrameReader::Read(int64_t index) {
  cv::Mat frame;
  Read(index, &frame);
  return frame;
}

void FrameReader::Read(int64_t index, cv::Mat* out) {
  FACEWORK_CHECK_MSG(index >= 0 && index < num_frames_, "frame ", index, " of ", num_frames_);
  cv::Mat& frame = *out;
  if (source_.kind == MediaSource::Kind::kImageSequence) {
    const std::string path = session_.Resolve(source_.ImagePath(index)).string();
    std::string bytes;
    try {
      bytes = ReadFile(path);
    } catch (const Error&) {
      throw Error(StrCat(what_, ": ", path, ": cannot read the image (missing or unreadable)"));
    }
    if (!EndsComplete(bytes)) {
      throw Error(StrCat(what_, ": ", path, ": truncated image (", bytes.size(),
                         " bytes, no end-of-image marker); expected a complete JPEG or PNG file"));
    }
    // Released, so that a failed decode leaves it empty; its buffer comes back
    // from the allocator.
    frame.release();
    frame.allocator = FrameAllocator();
    cv::imdecode(cv::Mat(1, static_cast<int>(bytes.size()), CV_8UC1, bytes.data()), cv::IMREAD_COLOR, &frame);
    if (frame.empty()) throw Error(StrCat(what_, ": ", path, ": cannot decode the image (corrupt or not an image)"));
    CheckSize(frame, path);
    return;
  }
  FACEWORK_CHECK_MSG(index >= next_, "video frames must be read in order");
  while (next_ <= index) {
    if (!video_->read(frame)) {
      throw Error(StrCat(what_, ": ", session_.Resolve(source_.path).string(), ": cannot decode frame ", next_, " of ",
                         num_frames_, " (truncated or corrupt video)"));
    }
    ++next_;
  }
  CheckSize(frame, StrCat(source_.path, " frame ", index));
}

}  // namespace facework
