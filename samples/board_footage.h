#ifndef FACEWORK_SAMPLES_BOARD_FOOTAGE_H_
#define FACEWORK_SAMPLES_BOARD_FOOTAGE_H_

#include <cstdint>
#include <vector>

#include <opencv2/core.hpp>

#include "capture/session.h"
#include "core/rigid3.h"
#include "samples/renderer.h"

namespace facework {

// The board the virtual operator holds: a 7 x 5 ChArUco board of 22 mm
// squares and 16 mm DICT_4X4_50 markers (15.4 x 11 cm).
BoardSpec DefaultCalibrationBoard();

// Where the operator holds the calibration board for each view: near the
// speaker's head, facing the rig, tilted up to about 40 degrees, with a few
// poses pushed to one side or turned so that some cameras miss them.
// world_from_board maps board coordinates (capture/board.h) to the world.
std::vector<Rigid3d> MakeBoardPoses(const BoardSpec& board, int num_poses, uint64_t seed);

// Renders the board held at a pose, seen by one camera, in front of the
// backdrop: the printed pattern with a 12 mm white margin, integrated over
// each pixel at PixelSampleOffsets() (samples/renderer.h) and lit like the
// face, then exposed with the camera's look.
// Returns in *corners_in_view how many inner corners project inside the image
// on the board's printed side.
void RenderBoardView(const FaceRenderer& renderer, const BoardSpec& board, const cv::Mat& pattern,
                     double pattern_px_per_m, const Rigid3d& world_from_board, uint64_t noise_seed,
                     cv::Mat* bgr, int* corners_in_view);

}  // namespace facework

#endif  // FACEWORK_SAMPLES_BOARD_FOOTAGE_H_
