#include "samples/renderer.h"

#include <algorithm>
#include <cmath>
#include <limits>

#include "core/error.h"
#include "core/random.h"

namespace facework {
namespace {

constexpr int kNoiseTableSize = 1 << 20;
constexpr float kInf = std::numeric_limits<float>::infinity();

struct RenderBuffers {
  cv::Mat depth, tri_id, bary, linear;
};

// Lattice value noise in [0, 1): a hash per integer point, smoothly
// interpolated (Perlin's smoothstep fade).
float Lattice(int x, int y, uint64_t seed) {
  const uint64_t h = SplitMix64(seed ^ (static_cast<uint64_t>(static_cast<uint32_t>(x)) << 32) ^
                                static_cast<uint32_t>(y));
  return static_cast<float>(h >> 40) / static_cast<float>(1 << 24);
}

float ValueNoise(float x, float y, uint64_t seed) {
  const int x0 = static_cast<int>(std::floor(x)), y0 = static_cast<int>(std::floor(y));
  const float fx = x - x0, fy = y - y0;
  const float sx = fx * fx * (3 - 2 * fx), sy = fy * fy * (3 - 2 * fy);
  const float a = Lattice(x0, y0, seed), b = Lattice(x0 + 1, y0, seed);
  const float c = Lattice(x0, y0 + 1, seed), d = Lattice(x0 + 1, y0 + 1, seed);
  return (a + (b - a) * sx) + ((c + (d - c) * sx) - (a + (b - a) * sx)) * sy;
}

cv::Vec3f Bilinear(const cv::Mat& image, float u, float v) {
  const float x = std::clamp(u * (image.cols - 1), 0.0f, image.cols - 1.001f);
  const float y = std::clamp(v * (image.rows - 1), 0.0f, image.rows - 1.001f);
  const int x0 = static_cast<int>(x), y0 = static_cast<int>(y);
  const float fx = x - x0, fy = y - y0;
  const cv::Vec3f* r0 = image.ptr<cv::Vec3f>(y0);
  const cv::Vec3f* r1 = image.ptr<cv::Vec3f>(y0 + 1);
  return (r0[x0] * (1 - fx) + r0[x0 + 1] * fx) * (1 - fy) + (r1[x0] * (1 - fx) + r1[x0 + 1] * fx) * fy;
}

float PowInt(float x, int n) {
  float r = 1.0f;
  while (n) {
    if (n & 1) r *= x;
    x *= x;
    n >>= 1;
  }
  return r;
}

struct Light {
  Eigen::Vector3f direction;  // towards the light, camera frame
  float intensity;
};

// Key light from above left, fill from the right, and ambient (world frame).
std::vector<Light> LightsInCamera(const Camera& camera) {
  const Eigen::Matrix3f r = camera.CameraFromWorld().rotation.toRotationMatrix().cast<float>();
  return {{r * Eigen::Vector3f(0.45f, 0.6f, 0.7f).normalized(), 0.78f},
          {r * Eigen::Vector3f(-0.7f, 0.05f, 0.7f).normalized(), 0.32f}};
}
constexpr float kAmbient = 0.16f;

// Blinn-Phong terms of all lights at a point with unit normal n seen along
// unit view: the Lambert sum and the specular sum (white light).
void BlinnPhong(const std::vector<Light>& lights, const Eigen::Vector3f& n, const Eigen::Vector3f& view,
                int shininess, float* diffuse, float* specular) {
  *diffuse = 0.0f;
  *specular = 0.0f;
  for (const Light& light : lights) {
    const float nl = n.dot(light.direction);
    if (nl <= 0) continue;
    *diffuse += light.intensity * nl;
    const Eigen::Vector3f half = (light.direction + view).normalized();
    *specular += light.intensity * PowInt(std::max(0.0f, n.dot(half)), shininess);
  }
}

// sRGB-like encoding of linear values in [0, 2) to 8 bits, by table.
const std::vector<uint8_t>& EncodeTable() {
  static const std::vector<uint8_t> table = [] {
    std::vector<uint8_t> t(1 << 15);
    for (size_t i = 0; i < t.size(); ++i) {
      const double linear = static_cast<double>(i) / (1 << 14);
      t[i] = static_cast<uint8_t>(std::clamp(std::pow(linear, 1.0 / 2.2) * 255.0 + 0.5, 0.0, 255.0));
    }
    return t;
  }();
  return table;
}

}  // namespace

CameraLook CameraLook::Random(uint64_t seed) {
  Rng rng(seed);
  CameraLook look;
  look.exposure = rng.Uniform(0.85, 1.2);
  look.white_balance = {rng.Uniform(0.85, 1.15), 1.0, rng.Uniform(0.85, 1.15)};
  look.vignetting = rng.Uniform(0.1, 0.3);
  look.read_noise = rng.Uniform(0.0015, 0.003);
  look.shot_noise = rng.Uniform(1.5e-4, 3e-4);
  return look;
}

std::array<float, 3> LinearAlbedo(const PaletteColour& colour) {
  std::array<float, 3> out{};
  for (int c = 0; c < 3; ++c) out[c] = static_cast<float>(std::pow(colour.rgb[c] / 255.0, 2.2));
  return out;
}

const std::array<Eigen::Vector2d, kPixelSamples>& PixelSampleOffsets() {
  // Sub-grid cells -8..7 in x and y (cell k spans [k, k + 1] / 16 px from
  // the centre); a sample sits at its cell's centre. Cell (x, y) and its
  // mirror (-1 - x, -1 - y) are both in the list (point symmetry).
  static const std::array<Eigen::Vector2d, kPixelSamples> offsets = [] {
    constexpr int kPattern[kPixelSamples][2] = {{-8, 4}, {-7, 0}, {-6, -4}, {-5, -8}, {-4, 2}, {-3, 6},
                                                {-2, -6}, {-1, 1}, {0, -2}, {1, 5},  {2, -7}, {3, -3},
                                                {4, 7},  {5, 3},  {6, -1}, {7, -5}};
    std::array<Eigen::Vector2d, kPixelSamples> out;
    for (int i = 0; i < kPixelSamples; ++i) {
      out[i] = Eigen::Vector2d((kPattern[i][0] + 0.5) / 16.0, (kPattern[i][1] + 0.5) / 16.0);
    }
    return out;
  }();
  return offsets;
}

const cv::Mat& SkinTexture() {
  static const cv::Mat texture = [] {
    constexpr int kSize = 1024;
    cv::Mat t(kSize, kSize, CV_32FC3);
    const cv::Vec3f base(0.56f, 0.37f, 0.29f);
    for (int y = 0; y < kSize; ++y) {
      for (int x = 0; x < kSize; ++x) {
        const float u = static_cast<float>(x) / kSize, v = static_cast<float>(y) / kSize;
        // Mottling (blood and pigment) at two scales, and pores.
        const float blotch = ValueNoise(u * 9, v * 9, 11) - 0.5f;
        const float red = ValueNoise(u * 23, v * 23, 12) - 0.5f;
        const float pores = ValueNoise(u * 300, v * 300, 13) - 0.5f;
        const float fine = ValueNoise(u * 120, v * 120, 14) - 0.5f;
        const float shade = 1.0f + 0.12f * blotch + 0.10f * pores + 0.06f * fine;
        t.at<cv::Vec3f>(y, x) = cv::Vec3f(base[0] * shade * (1 + 0.08f * red), base[1] * shade,
                                          base[2] * shade * (1 - 0.05f * red));
      }
    }
    return t;
  }();
  return texture;
}

const cv::Mat& GaussianNoiseTable() {
  static const cv::Mat table = [] {
    cv::Mat t(1, kNoiseTableSize, CV_32F);
    Rng rng(0x6e6f697365ULL);
    for (int i = 0; i < kNoiseTableSize; ++i) t.at<float>(0, i) = static_cast<float>(rng.Normal());
    return t;
  }();
  return table;
}

FaceRenderer::FaceRenderer(const Camera& camera, const CameraLook& look, uint64_t seed)
    : camera_(camera), look_(look) {
  FACEWORK_CHECK(camera.width > 0 && camera.height > 0);
  const int w = camera.width, h = camera.height;
  rays_.create(h, w, CV_32FC2);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const Eigen::Vector3d ray = camera.Unproject(Eigen::Vector2d(x, y));
      rays_.at<cv::Vec2f>(y, x) = cv::Vec2f(static_cast<float>(ray.x()), static_cast<float>(ray.y()));
    }
  }
  // A matte backdrop: a vertical gradient, soft blotches and fine grain.
  background_.create(h, w, CV_32FC3);
  vignette_.create(h, w, CV_32F);
  Rng rng(seed);
  const cv::Vec3f wall(static_cast<float>(rng.Uniform(0.12, 0.18)), static_cast<float>(rng.Uniform(0.13, 0.19)),
                       static_cast<float>(rng.Uniform(0.15, 0.21)));
  const uint64_t noise_seed = rng.NextU64();
  const double diagonal2 = 0.25 * (static_cast<double>(w) * w + static_cast<double>(h) * h);
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      const float g = 1.1f - 0.25f * static_cast<float>(y) / h;
      const float n = 1.0f + 0.10f * (ValueNoise(x / 90.0f, y / 90.0f, noise_seed) - 0.5f) +
                      0.04f * (ValueNoise(x / 3.0f, y / 3.0f, noise_seed + 1) - 0.5f);
      background_.at<cv::Vec3f>(y, x) = wall * (g * n);
      const double dx = x - camera.intrinsics.cx(), dy = y - camera.intrinsics.cy();
      vignette_.at<float>(y, x) = static_cast<float>(1.0 - look.vignetting * (dx * dx + dy * dy) / diagonal2);
    }
  }
}

FaceRenderer::~FaceRenderer() = default;

Eigen::Vector2d FaceRenderer::RayAt(double u, double v) const {
  const int w = rays_.cols, h = rays_.rows;
  if (u < 0 || v < 0 || u > w - 1 || v > h - 1) {
    const Eigen::Vector3d ray = camera_.Unproject(Eigen::Vector2d(u, v));
    return ray.head<2>();
  }
  const int x0 = std::min(static_cast<int>(u), w - 2), y0 = std::min(static_cast<int>(v), h - 2);
  const double fx = u - x0, fy = v - y0;
  const cv::Vec2f* r0 = rays_.ptr<cv::Vec2f>(y0);
  const cv::Vec2f* r1 = rays_.ptr<cv::Vec2f>(y0 + 1);
  const cv::Vec2f top = r0[x0] * static_cast<float>(1 - fx) + r0[x0 + 1] * static_cast<float>(fx);
  const cv::Vec2f bottom = r1[x0] * static_cast<float>(1 - fx) + r1[x0 + 1] * static_cast<float>(fx);
  const cv::Vec2f r = top * static_cast<float>(1 - fy) + bottom * static_cast<float>(fy);
  return Eigen::Vector2d(r[0], r[1]);
}

void FaceRenderer::Expose(const cv::Mat& linear, uint64_t noise_seed, cv::Mat* bgr) const {
  const int w = linear.cols, h = linear.rows;
  bgr->create(h, w, CV_8UC3);
  const std::vector<uint8_t>& encode = EncodeTable();
  const float* noise = GaussianNoiseTable().ptr<float>(0);
  Rng rng(noise_seed);
  const float gain[3] = {static_cast<float>(look_.exposure * look_.white_balance[0]),
                         static_cast<float>(look_.exposure * look_.white_balance[1]),
                         static_cast<float>(look_.exposure * look_.white_balance[2])};
  const float read2 = static_cast<float>(look_.read_noise * look_.read_noise);
  const float shot = static_cast<float>(look_.shot_noise);
  const int max_index = static_cast<int>(encode.size()) - 1;
  for (int y = 0; y < h; ++y) {
    const cv::Vec3f* in = linear.ptr<cv::Vec3f>(y);
    const float* vig = vignette_.ptr<float>(y);
    uint8_t* out = bgr->ptr<uint8_t>(y);
    // A random window of the noise table for each row.
    const size_t offset = rng.UniformInt(kNoiseTableSize - 3 * w);
    const float* g = noise + offset;
    for (int x = 0; x < w; ++x) {
      for (int c = 0; c < 3; ++c) {
        const float signal = std::max(0.0f, in[x][c] * gain[c] * vig[x]);
        const float value = signal + std::sqrt(read2 + shot * signal) * g[3 * x + c];
        const int index = std::clamp(static_cast<int>(value * (1 << 14)), 0, max_index);
        out[3 * x + (2 - c)] = encode[index];  // RGB -> BGR
      }
    }
  }
}

void FaceRenderer::Render(const FaceScene& scene, uint64_t noise_seed, cv::Mat* bgr,
                          std::vector<BeadView>* views, cv::Mat* depth_out) const {
  FACEWORK_CHECK(scene.face != nullptr);
  const VirtualFace& face = *scene.face;
  const TriangleMesh& mesh = face.rest_mesh();
  const int w = camera_.width, h = camera_.height;
  const int nv = mesh.num_vertices();
  FACEWORK_CHECK_EQ(static_cast<int>(scene.vertices.size()), nv);
  const Rigid3d camera_from_world = camera_.CameraFromWorld();
  const Eigen::Matrix3d rotation = camera_from_world.rotation.toRotationMatrix();
  const double* intr = camera_.intrinsics.data();

  // Vertices in the camera frame and in pixels.
  std::vector<Eigen::Vector3f> p_cam(nv), n_cam(nv);
  std::vector<Eigen::Vector2f> pixel(nv);
  std::vector<uint8_t> in_front(nv);
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d pc = camera_from_world * scene.vertices[v];
    p_cam[v] = pc.cast<float>();
    n_cam[v] = (rotation * scene.normals[v]).cast<float>();
    Eigen::Vector2d px = Eigen::Vector2d::Zero();
    in_front[v] = pc.z() > 0.01 && ProjectCameraPoint(intr, pc.data(), px.data());
    pixel[v] = px.cast<float>();
  }
  // Rasterise into a G-buffer: triangle id and perspective-correct
  // barycentrics per pixel centre. The buffers are kept per thread: a fresh
  // allocation per frame costs more in page faults than the rendering.
  thread_local RenderBuffers buffers;
  cv::Mat& depth = buffers.depth;
  cv::Mat& tri_id = buffers.tri_id;
  cv::Mat& bary = buffers.bary;
  depth.create(h, w, CV_32F);
  depth.setTo(cv::Scalar(kInf));
  tri_id.create(h, w, CV_32S);
  tri_id.setTo(cv::Scalar(-1));
  bary.create(h, w, CV_32FC2);
  for (int t = 0; t < mesh.num_triangles(); ++t) {
    const auto& tri = mesh.triangles[t];
    if (!in_front[tri[0]] || !in_front[tri[1]] || !in_front[tri[2]]) continue;
    const Eigen::Vector2f a = pixel[tri[0]], b = pixel[tri[1]], c = pixel[tri[2]];
    const float area = (b.x() - a.x()) * (c.y() - a.y()) - (b.y() - a.y()) * (c.x() - a.x());
    if (std::abs(area) < 1e-9f) continue;
    const int x0 = std::max(0, static_cast<int>(std::ceil(std::min({a.x(), b.x(), c.x()}))));
    const int x1 = std::min(w - 1, static_cast<int>(std::floor(std::max({a.x(), b.x(), c.x()}))));
    const int y0 = std::max(0, static_cast<int>(std::ceil(std::min({a.y(), b.y(), c.y()}))));
    const int y1 = std::min(h - 1, static_cast<int>(std::floor(std::max({a.y(), b.y(), c.y()}))));
    if (x0 > x1 || y0 > y1) continue;
    const float iz0 = 1.0f / p_cam[tri[0]].z(), iz1 = 1.0f / p_cam[tri[1]].z(), iz2 = 1.0f / p_cam[tri[2]].z();
    const float inv_area = 1.0f / area;
    for (int y = y0; y <= y1; ++y) {
      float* drow = depth.ptr<float>(y);
      int* trow = tri_id.ptr<int>(y);
      cv::Vec2f* brow = bary.ptr<cv::Vec2f>(y);
      for (int x = x0; x <= x1; ++x) {
        const float px = static_cast<float>(x), py = static_cast<float>(y);
        const float w1 = ((px - a.x()) * (c.y() - a.y()) - (py - a.y()) * (c.x() - a.x())) * inv_area;
        const float w2 = ((b.x() - a.x()) * (py - a.y()) - (b.y() - a.y()) * (px - a.x())) * inv_area;
        const float w0 = 1.0f - w1 - w2;
        if (w0 < 0 || w1 < 0 || w2 < 0) continue;
        const float iz = w0 * iz0 + w1 * iz1 + w2 * iz2;
        const float z = 1.0f / iz;
        if (z >= drow[x]) continue;
        drow[x] = z;
        trow[x] = t;
        brow[x] = cv::Vec2f(w1 * iz1 * z, w2 * iz2 * z);
      }
    }
  }
  // Per-vertex shading attributes.
  std::vector<float> side(nv), shine(nv);
  const Eigen::Vector3d nose_tip(0.0, -0.004, 0.045);
  const Eigen::Vector3d forehead(0.0, 0.055, 0.03);
  for (int v = 0; v < nv; ++v) {
    const Eigen::Vector3d& r = mesh.vertices[v];
    side[v] = r.y() > VirtualFace::MouthLineY(r.x()) ? 1.0f : -1.0f;
    // Oily skin on the nose and forehead: a specular distractor.
    shine[v] = static_cast<float>(0.05 + 0.35 * std::exp(-(r - nose_tip).squaredNorm() / (0.012 * 0.012)) +
                                  0.12 * std::exp(-(r - forehead).squaredNorm() / (0.03 * 0.03)));
  }
  const std::vector<Light> lights = LightsInCamera(camera_);
  const bool has_uv = !mesh.uvs.empty();
  const cv::Mat& texture = SkinTexture();
  cv::Mat& linear = buffers.linear;
  background_.copyTo(linear);
  for (int y = 0; y < h; ++y) {
    const int* trow = tri_id.ptr<int>(y);
    const cv::Vec2f* brow = bary.ptr<cv::Vec2f>(y);
    cv::Vec3f* out = linear.ptr<cv::Vec3f>(y);
    for (int x = 0; x < w; ++x) {
      const int t = trow[x];
      if (t < 0) continue;
      const auto& tri = mesh.triangles[t];
      const float b1 = brow[x][0], b2 = brow[x][1], b0 = 1.0f - b1 - b2;
      const Eigen::Vector3f p = b0 * p_cam[tri[0]] + b1 * p_cam[tri[1]] + b2 * p_cam[tri[2]];
      Eigen::Vector3f n = (b0 * n_cam[tri[0]] + b1 * n_cam[tri[1]] + b2 * n_cam[tri[2]]).normalized();
      const Eigen::Vector3f view = -p.normalized();
      if (n.dot(view) < 0) n = -n;
      cv::Vec3f albedo;
      float ks = b0 * shine[tri[0]] + b1 * shine[tri[1]] + b2 * shine[tri[2]];
      int shininess = 24;
      const SurfaceMaterial material = face.triangle_materials()[t];
      if (material == SurfaceMaterial::kMouth) {
        const float s = b0 * side[tri[0]] + b1 * side[tri[1]] + b2 * side[tri[2]];
        albedo = std::abs(s) > 0.55f ? cv::Vec3f(0.62f, 0.58f, 0.50f) : cv::Vec3f(0.07f, 0.02f, 0.02f);
        ks = std::abs(s) > 0.55f ? 0.15f : 0.02f;
      } else {
        cv::Vec3f skin(0.56f, 0.37f, 0.29f);
        if (has_uv) {
          const Eigen::Vector2d uv = b0 * mesh.uvs[tri[0]] + b1 * mesh.uvs[tri[1]] + b2 * mesh.uvs[tri[2]];
          skin = Bilinear(texture, static_cast<float>(uv.x()), static_cast<float>(uv.y()));
        }
        if (material == SurfaceMaterial::kCollar) {
          albedo = cv::Vec3f(0.05f, 0.10f, 0.50f) * (0.6f + skin[1]);
          ks = 0.02f;
        } else {
          const std::vector<double>& red = face.vertex_lip_redness();
          const float lip = static_cast<float>(b0 * red[tri[0]] + b1 * red[tri[1]] + b2 * red[tri[2]]);
          albedo = skin * (1 - lip) + cv::Vec3f(0.52f, 0.14f, 0.15f) * lip;
          if (lip > 0.3f) shininess = 40;
        }
      }
      float diffuse, specular;
      BlinnPhong(lights, n, view, shininess, &diffuse, &specular);
      out[x] = albedo * (kAmbient + diffuse) + cv::Vec3f(1, 1, 1) * (ks * specular);
    }
  }
  // Beads, far to near, ray-traced against the depth buffer.
  const int num_beads = scene.bead_centres.empty() ? 0 : static_cast<int>(scene.bead_centres[0].size());
  const int num_times = static_cast<int>(scene.bead_centres.size());
  if (views) views->assign(num_beads, BeadView{});
  std::vector<std::vector<Eigen::Vector3d>> centres(num_times, std::vector<Eigen::Vector3d>(num_beads));
  std::vector<std::pair<double, int>> order;
  for (int b = 0; b < num_beads; ++b) {
    for (int k = 0; k < num_times; ++k) centres[k][b] = camera_from_world * scene.bead_centres[k][b];
    order.emplace_back(-centres[num_times / 2][b].z(), b);
  }
  std::sort(order.begin(), order.end());
  const double radius = scene.bead_radius_m;
  const double r2 = radius * radius;
  for (const auto& [neg_z, b] : order) {
    // Bounding box over the exposure.
    double u0 = 1e9, u1 = -1e9, v0 = 1e9, v1 = -1e9;
    bool ok = true;
    for (int k = 0; k < num_times; ++k) {
      Eigen::Vector2d px = Eigen::Vector2d::Zero();
      if (centres[k][b].z() < 0.05 || !ProjectCameraPoint(intr, centres[k][b].data(), px.data())) {
        ok = false;
        break;
      }
      const double r_px = 1.3 * camera_.intrinsics.fx() * radius / centres[k][b].z() + 1.5;
      u0 = std::min(u0, px.x() - r_px);
      u1 = std::max(u1, px.x() + r_px);
      v0 = std::min(v0, px.y() - r_px);
      v1 = std::max(v1, px.y() + r_px);
    }
    if (!ok || u1 < -50 || v1 < -50 || u0 > w + 50 || v0 > h + 50) continue;
    const cv::Vec3f albedo(scene.bead_albedo[b][0], scene.bead_albedo[b][1], scene.bead_albedo[b][2]);
    int total = 0, visible = 0;
    const int box_x = static_cast<int>(std::floor(u0)), box_y = static_cast<int>(std::floor(v0));
    for (int y = box_y; y <= static_cast<int>(std::ceil(v1)); ++y) {
      for (int x = box_x; x <= static_cast<int>(std::ceil(u1)); ++x) {
        const bool inside = x >= 0 && y >= 0 && x < w && y < h;
        const float mesh_z = inside ? depth.at<float>(y, x) : -1.0f;
        cv::Vec3f sum(0, 0, 0);
        int hits = 0;
        const std::array<Eigen::Vector2d, kPixelSamples>& samples = PixelSampleOffsets();
        for (int s = 0; s < kPixelSamples; ++s) {
          const double u = x + samples[s].x();
          const double v = y + samples[s].y();
          // Time samples interleaved over the box (indices from its corner,
          // which may lie outside the image: never negative).
          const int k = (s + 3 * (x - box_x) + 5 * (y - box_y)) % num_times;
          const Eigen::Vector2d ray = RayAt(u, v);
          const Eigen::Vector3d d(ray.x(), ray.y(), 1.0);
          const Eigen::Vector3d& c = centres[k][b];
          const double qa = d.squaredNorm(), qb = d.dot(c), qc = c.squaredNorm() - r2;
          const double disc = qb * qb - qa * qc;
          if (disc < 0) continue;
          const double t = (qb - std::sqrt(disc)) / qa;  // camera z of the hit
          ++total;
          if (!inside || t >= mesh_z - 2e-4) continue;
          ++visible;
          ++hits;
          const Eigen::Vector3f n = ((t * d - c) / radius).cast<float>();
          const Eigen::Vector3f view = -d.normalized().cast<float>();
          float diffuse, specular;
          BlinnPhong(lights, n, view, 64, &diffuse, &specular);
          sum += albedo * (kAmbient + 0.05f + diffuse) + cv::Vec3f(1, 1, 1) * (0.7f * specular);
        }
        if (inside && hits > 0) {
          cv::Vec3f& pixel_value = linear.at<cv::Vec3f>(y, x);
          pixel_value = (sum + pixel_value * static_cast<float>(kPixelSamples - hits)) / static_cast<float>(kPixelSamples);
        }
      }
    }
    if (views && total > 0) (*views)[b].visible_fraction = static_cast<float>(visible) / total;
  }
  Expose(linear, noise_seed, bgr);
  if (depth_out) depth.copyTo(*depth_out);
}

}  // namespace facework
