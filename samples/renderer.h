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
// 4x4 supersampled and motion-blurred), a textured backdrop, then the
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

// Linear RGB in [0, 1] of a palette colour's nominal sRGB (gamma 2.2), the
// albedo a bead of that colour is rendered with.
std::array<float, 3> LinearAlbedo(const PaletteColour& colour);

// The procedural skin texture (linear RGB, CV_32FC3) sampled by UV.
const cv::Mat& SkinTexture();

// A table of standard normal draws shared by all noise (CV_32F, 1 x 2^20).
const cv::Mat& GaussianNoiseTable();

}  // namespace facework

#endif  // FACEWORK_SAMPLES_RENDERER_H_
