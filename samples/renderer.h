#ifndef FACEWORK_SAMPLES_RENDERER_H_
#define FACEWORK_SAMPLES_RENDERER_H_

#include <array>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>
#include <opencv2/core.hpp>

#include "capture/session.h"
#include "core/camera.h"
#include "fitting/face_mesh.h"
#include "samples/virtual_face.h"

namespace facework {

// How one physical camera turns light into pixels: exposure, white balance,
// vignetting and sensor noise differ per camera (as they do between real
// cameras of a rig).
struct CameraLook {
  double exposure = 1.0;                        // linear gain
  std::array<double, 3> white_balance{1, 1, 1};  // R, G, B gains
  double vignetting = 0.2;                      // relative fall-off at the corners
  double read_noise = 0.002;                    // sd of additive noise (linear units)
  double shot_noise = 2e-4;                     // variance per unit of signal
  // A plausible look drawn from a seed.
  static CameraLook Random(uint64_t seed);
};

// What is in front of one camera at one frame, in the world frame [m].
struct FaceScene {
  const VirtualFace* face = nullptr;
  std::vector<Eigen::Vector3d> vertices;  // deformed mesh at mid-exposure
  std::vector<Eigen::Vector3d> normals;   // its unit vertex normals
  // Bead centres at `num_time_samples` instants spread over the exposure
  // (motion blur): bead_centres[time][bead]. One instant: no blur.
  std::vector<std::vector<Eigen::Vector3d>> bead_centres;
  std::vector<std::array<float, 3>> bead_albedo;  // linear RGB per bead
  double bead_radius_m = 0.0015;
};

// Per-bead result of rendering one view.
struct BeadView {
  // Share of the bead's silhouette samples (over the exposure) that are not
  // hidden by the face and lie inside the image: 1 fully visible, 0 hidden.
  float visible_fraction = 0.0f;
};

// A software renderer for one camera: a z-buffered rasteriser for the skin
// (deferred Blinn-Phong shading of a procedural skin texture, lip vermilion,
// mouth cavity with teeth, the collar), ray-traced beads (glossy spheres,
// sampled at PixelSampleOffsets() and motion-blurred), a textured backdrop, then the
// camera's exposure, white balance, vignetting, shot and read noise, sRGB
// encoding and 8-bit quantisation. Lens distortion is exact at every vertex
// and ray. Deterministic for a given seed; Render() is const and thread-safe.
class FaceRenderer {
 public:
  FaceRenderer(const Camera& camera, const CameraLook& look, uint64_t seed);
  ~FaceRenderer();

  const Camera& camera() const { return camera_; }

  // Renders a frame into an 8-bit BGR image; fills `views` (one per bead) if
  // not null, and the depth buffer [m, camera z] if not null.
  void Render(const FaceScene& scene, uint64_t noise_seed, cv::Mat* bgr,
              std::vector<BeadView>* views, cv::Mat* depth = nullptr) const;

  // The plain backdrop through the camera (for board footage and tests).
  const cv::Mat& background() const { return background_; }
  // Applies the camera's look and noise to a linear RGB float image.
  void Expose(const cv::Mat& linear_rgb, uint64_t noise_seed, cv::Mat* bgr) const;
  // Undistorted unit-depth ray (x, y) through a (sub)pixel position.
  Eigen::Vector2d RayAt(double u, double v) const;

 private:
  Camera camera_;
  CameraLook look_;
  cv::Mat background_;  // CV_32FC3 linear RGB
  cv::Mat rays_;        // CV_32FC2 per pixel centre
  cv::Mat vignette_;    // CV_32F
};

// The points at which the renderer samples a pixel to integrate it over its
// area (beads and board footage), as offsets [px] from the pixel centre, each
// in (-0.5, 0.5). A regular n x n grid has rows and columns of n samples, so
// an edge within a few degrees of an image axis moves in 1/n px steps (up to
// 1/(2n) px off) whatever its sub-pixel position, where a real sensor
// integrates the light over the pixel. This is a 16-sample N-rooks pattern:
// the samples take 16 distinct x and 16 distinct y values on a 1/16 px
// sub-grid (at least 0.19 px apart), so an image-aligned edge is off by at most
// 1/32 px. It is point-symmetric about the pixel centre, as the pixel's
// aperture is: an odd-moment asymmetry would shift every X-junction of a view
// the same way for its edge directions, a bias rather than noise. Among such
// patterns it was picked (by a search on straight edges, no scene data) for
// the worst rms position error over 8 px of edge across sub-pixel positions:
// at most 0.030 px at any orientation up to 44 degrees from an axis and 0.048
// px at 45 (a regular 3 x 3 grid: 0.096 px at 0 and at 45). The same for
// every pixel, so rendering stays deterministic.
constexpr int kPixelSamples = 16;
const std::array<Eigen::Vector2d, kPixelSamples>& PixelSampleOffsets();

// Linear RGB in [0, 1] of a palette colour's nominal sRGB (gamma 2.2), the
// albedo a bead of that colour is rendered with.
std::array<float, 3> LinearAlbedo(const PaletteColour& colour);

// The procedural skin texture (linear RGB, CV_32FC3) sampled by UV.
const cv::Mat& SkinTexture();

// A table of standard normal draws shared by all noise (CV_32F, 1 x 2^20).
const cv::Mat& GaussianNoiseTable();

}  // namespace facework

#endif  // FACEWORK_SAMPLES_RENDERER_H_
