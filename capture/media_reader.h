#ifndef FACEWORK_CAPTURE_MEDIA_READER_H_
#define FACEWORK_CAPTURE_MEDIA_READER_H_

#include <cstdint>
#include <filesystem>
#include <memory>
#include <string>

#include <opencv2/core.hpp>
#include <opencv2/videoio.hpp>

#include "capture/session.h"

namespace facework {

// Reads the frames of a camera's footage, a video file or an image sequence,
// in order. Errors are facework::Error naming the camera, the file and what
// went wrong: a video OpenCV cannot open ("corrupt or not a video"), an image
// that does not decode, a frame of the wrong size.
class FrameReader {
 public:
  // `what` names the footage in messages, e.g. "camera cam0".
  FrameReader(const Session& session, const MediaSource& source, const std::string& what,
              int expected_width = 0, int expected_height = 0);

  // Frames in the footage (counted for videos, by reading if the container
  // does not say).
  int64_t num_frames() const { return num_frames_; }
  // The name of a frame for reports: "board_07" for an image, "frame 12".
  std::string FrameName(int64_t index) const;
  // Frame `index` as 8-bit BGR. Videos must be read in increasing order.
  cv::Mat Read(int64_t index);
  // The same into *frame, reusing its buffer when it has the frame's size:
  // a frame decoded into fresh memory costs a page fault every 4 KB, which
  // made tracking a third slower (kept buffers: `facework track` 23 -> 12 s
  // on a 2430-frame, 4-camera session, system time 9 -> 0.9 s).
  void Read(int64_t index, cv::Mat* frame);

 private:
  void CheckSize(const cv::Mat& frame, const std::string& where) const;

  const Session& session_;
  MediaSource source_;
  std::string what_;
  int width_ = 0;
  int height_ = 0;
  int64_t num_frames_ = 0;
  int64_t next_ = 0;
  std::unique_ptr<cv::VideoCapture> video_;
};

}  // namespace facework

#endif  // FACEWORK_CAPTURE_MEDIA_READER_H_
