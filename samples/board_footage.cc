#include "samples/board_footage.h"

#include <array>
#include <cmath>

#include <Eigen/Geometry>

#include "capture/board.h"
#include "core/random.h"

namespace facework {
namespace {
constexpr double kMargin_m = 0.012;
}  // namespace

BoardSpec DefaultCalibrationBoard() {
  BoardSpec board;
  board.type = BoardSpec::Type::kCharuco;
  board.squares_x = 7;
  board.squares_y = 5;
  board.square_size_m = 0.022;
  board.marker_size_m = 0.016;
  board.dictionary = "DICT_4X4_50";
  return board;
}

std::vector<Rigid3d> MakeBoardPoses(const BoardSpec& board, int num_poses, uint64_t seed) {
  Rng rng(seed);
  const Eigen::Vector3d size(board.squares_x * board.square_size_m, board.squares_y * board.square_size_m, 0);
  std::vector<Rigid3d> poses;
  for (int i = 0; i < num_poses; ++i) {
    // Every fifth pose is pushed far to one side or turned hard, so that
    // some cameras see it badly or not at all.
    const bool hard = i % 5 == 4;
    const double side = (i / 5) % 2 == 0 ? 1.0 : -1.0;
    // Centres spread so that the board reaches every part of the images
    // (the principal point and the distortion are only seen there), tilts
    // of 15-45 degrees so that the focal length is seen.
    Eigen::Vector3d centre(rng.Uniform(-0.08, 0.08), rng.Uniform(-0.09, 0.03), rng.Uniform(-0.10, 0.08));
    // The operator turns the board towards one part of the rig or another
    // (a yaw across the cameras' arc), then tilts it.
    const auto draw_tilt = [&rng]() { return (rng.Bernoulli(0.5) ? 1.0 : -1.0) * rng.Uniform(10, 40); };
    double tilt_x = draw_tilt(), tilt_y = rng.Uniform(-50, 50) + 0.5 * draw_tilt();
    if (hard) {
      centre.x() = side * rng.Uniform(0.12, 0.15);
      tilt_y = side * rng.Uniform(50, 65);
    }
    const double roll = rng.Uniform(-30, 30);
    constexpr double kDeg = M_PI / 180.0;
    // Base orientation: printed face towards +z (the rig), board x along
    // world x, board y down.
    const Eigen::Quaterniond base(Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()));
    const Eigen::Quaterniond tilt = Eigen::AngleAxisd(tilt_y * kDeg, Eigen::Vector3d::UnitY()) *
                                    Eigen::AngleAxisd(tilt_x * kDeg, Eigen::Vector3d::UnitX()) *
                                    Eigen::AngleAxisd(roll * kDeg, Eigen::Vector3d::UnitZ());
    const Eigen::Quaterniond r = tilt * base;
    poses.emplace_back(r, centre - r * (0.5 * size));
  }
  return poses;
}

void RenderBoardView(const FaceRenderer& renderer, const BoardSpec& board, const cv::Mat& pattern,
                     double px_per_m, const Rigid3d& world_from_board, uint64_t noise_seed, cv::Mat* bgr,
                     int* corners_in_view) {
  const Camera& camera = renderer.camera();
  const Rigid3d camera_from_board = camera.CameraFromWorld() * world_from_board;
  const Rigid3d board_from_camera = camera_from_board.Inverse();
  const Eigen::Vector3d normal = camera_from_board.rotation * Eigen::Vector3d::UnitZ();
  const Eigen::Vector3d origin = camera_from_board.translation;
  const double width = board.squares_x * board.square_size_m;
  const double height = board.squares_y * board.square_size_m;
  // Lambert shading of the board as a whole (it is flat).
  const Eigen::Vector3d light = (camera.CameraFromWorld().rotation * Eigen::Vector3d(0.45, 0.6, 0.7)).normalized();
  const double facing = -normal.dot(light);  // printed side faces -z_board
  const double shade = 0.16 + 0.9 * std::max(0.0, facing);
  cv::Mat linear = renderer.background().clone();
  // Only pixels near the board's projected outline can see it.
  int x0 = camera.width, x1 = -1, y0 = camera.height, y1 = -1;
  for (int i = 0; i <= 8; ++i) {
    for (int j = 0; j <= 8; ++j) {
      const Eigen::Vector3d p(-kMargin_m + i * (width + 2 * kMargin_m) / 8, -kMargin_m + j * (height + 2 * kMargin_m) / 8, 0);
      const std::optional<Eigen::Vector2d> px = camera.ProjectFromCamera(camera_from_board * p);
      if (!px) {
        x0 = y0 = 0;
        x1 = camera.width - 1;
        y1 = camera.height - 1;
        continue;
      }
      x0 = std::min(x0, static_cast<int>(px->x()) - 4);
      x1 = std::max(x1, static_cast<int>(px->x()) + 4);
      y0 = std::min(y0, static_cast<int>(px->y()) - 4);
      y1 = std::max(y1, static_cast<int>(px->y()) + 4);
    }
  }
  x0 = std::max(x0, 0);
  y0 = std::max(y0, 0);
  x1 = std::min(x1, camera.width - 1);
  y1 = std::min(y1, camera.height - 1);
  // Integrated over each pixel at an irregular 16-sample pattern: a regular
  // grid would move near-axis edges, hence the corners, in steps.
  const std::array<Eigen::Vector2d, kPixelSamples>& samples = PixelSampleOffsets();
  for (int y = y0; y <= y1; ++y) {
    cv::Vec3f* row = linear.ptr<cv::Vec3f>(y);
    for (int x = x0; x <= x1; ++x) {
      double sum = 0.0;
      int on_board = 0;
      for (const Eigen::Vector2d& sample : samples) {
        const Eigen::Vector2d ray = renderer.RayAt(x + sample.x(), y + sample.y());
        const Eigen::Vector3d d(ray.x(), ray.y(), 1.0);
        const double denom = normal.dot(d);
        if (std::abs(denom) < 1e-9) continue;
        const double t = normal.dot(origin) / denom;
        if (t <= 0) continue;
        const Eigen::Vector3d b = board_from_camera * (t * d);
        if (b.x() < -kMargin_m || b.y() < -kMargin_m || b.x() > width + kMargin_m || b.y() > height + kMargin_m) continue;
        ++on_board;
        double albedo = 0.82;
        if (denom < 0) {  // the back of the board
          albedo = 0.35;
        } else if (b.x() >= 0 && b.y() >= 0 && b.x() < width && b.y() < height) {
          const int px = std::min(pattern.cols - 1, static_cast<int>(b.x() * px_per_m));
          const int py = std::min(pattern.rows - 1, static_cast<int>(b.y() * px_per_m));
          albedo = pattern.at<uint8_t>(py, px) > 127 ? 0.82 : 0.04;
        }
        sum += albedo;
      }
      if (on_board == 0) continue;
      const float cover = static_cast<float>(on_board) / kPixelSamples;
      const float value = static_cast<float>(shade * sum / on_board);
      row[x] = row[x] * (1.0f - cover) + cv::Vec3f(value, value, value * 0.97f) * cover;
    }
  }
  renderer.Expose(linear, noise_seed, bgr);
  int count = 0;
  for (const Eigen::Vector3d& corner : BoardCorners(board)) {
    const Eigen::Vector3d in_camera = camera_from_board * corner;
    const std::optional<Eigen::Vector2d> px = camera.ProjectFromCamera(in_camera);
    if (px && camera.InImage(*px, 2.0) && normal.dot(in_camera) > 0) ++count;
  }
  *corners_in_view = count;
}

}  // namespace facework
