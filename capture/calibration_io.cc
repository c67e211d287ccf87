#include "capture/calibration_io.h"

#include <array>
#include <cmath>
#include <set>

#include <nlohmann/json.hpp>

#include "core/atomic_file.h"
#include "core/error.h"
#include "core/json_reader.h"

namespace facework {
namespace {
constexpr char kFormatTag[] = "facework-calibration";
constexpr char kModel[] = "opencv-pinhole-k1k2p1p2k3";

// The five distortion entries of a CameraIntrinsics-ordered array, in
// OpenCV's order [k1, k2, p1, p2, k3] (values or their deviations).
nlohmann::json DistortionJson(const std::array<double, CameraIntrinsics::kNumParams>& p) {
  return {p[CameraIntrinsics::kK1], p[CameraIntrinsics::kK2], p[CameraIntrinsics::kP1], p[CameraIntrinsics::kP2],
          p[CameraIntrinsics::kK3]};
}
}  // namespace

const CameraCalibration* Calibration::Find(const std::string& id) const {
  for (const CameraCalibration& c : cameras) {
    if (c.camera.id == id) return &c;
  }
  return nullptr;
}

void WriteCalibration(const Calibration& calibration, const std::filesystem::path& path) {
  nlohmann::json j = {{"format", kFormatTag}, {"format_version", 1}, {"model", kModel}};
  j["cameras"] = nlohmann::json::array();
  for (const CameraCalibration& c : calibration.cameras) {
    const Camera& cam = c.camera;
    const auto& p = cam.intrinsics.params;
    const Eigen::Quaterniond& q = cam.world_from_camera.rotation;
    const Eigen::Vector3d& t = cam.world_from_camera.translation;
    nlohmann::json e = {
        {"id", cam.id},
        {"width", cam.width},
        {"height", cam.height},
        {"fx", p[CameraIntrinsics::kFx]},
        {"fy", p[CameraIntrinsics::kFy]},
        {"cx", p[CameraIntrinsics::kCx]},
        {"cy", p[CameraIntrinsics::kCy]},
        {"distortion", DistortionJson(p)},
        {"world_from_camera",
         {{"rotation_wxyz", {q.w(), q.x(), q.y(), q.z()}},
          {"translation_m", {t.x(), t.y(), t.z()}}}}};
    if (c.rms_px) e["rms_px"] = *c.rms_px;
    if (!c.views.empty()) {
      e["views"] = nlohmann::json::array();
      for (const ViewResidual& v : c.views) e["views"].push_back({{"view", v.view}, {"rms_px", v.rms_px}});
    }
    if (c.intrinsics_sd) {
      const auto& sd = *c.intrinsics_sd;
      e["intrinsics_sd"] = {{"fx", sd[CameraIntrinsics::kFx]},
                            {"fy", sd[CameraIntrinsics::kFy]},
                            {"cx", sd[CameraIntrinsics::kCx]},
                            {"cy", sd[CameraIntrinsics::kCy]},
                            {"distortion", DistortionJson(sd)}};
    }
    j["cameras"].push_back(e);
  }
  WriteFileAtomically(path, j.dump(2) + "\n");
}

Calibration ReadCalibration(const std::filesystem::path& path) {
  const nlohmann::json json = JsonValue::ParseFile(path);
  const JsonValue root(json, path.string(), "");
  root.ExpectOnlyKeys({"format", "format_version", "model", "cameras"});
  if (root.Member("format").String() != kFormatTag) {
    root.Member("format").Fail(StrCat("expected \"", kFormatTag, "\", ", root.Member("format").Got()));
  }
  root.Member("format_version").IntegerInRange(1, 1);
  if (root.Member("model").String() != kModel) {
    root.Member("model").Fail(StrCat("expected \"", kModel, "\", ", root.Member("model").Got()));
  }
  Calibration calibration;
  std::set<std::string> ids;
  const JsonValue cameras = root.Member("cameras");
  for (size_t i = 0; i < cameras.ArraySize(); ++i) {
    const JsonValue c = cameras.Element(i);
    c.ExpectOnlyKeys({"id", "width", "height", "fx", "fy", "cx", "cy", "distortion",
                      "world_from_camera", "rms_px", "views", "intrinsics_sd"});
    CameraCalibration cc;
    Camera& cam = cc.camera;
    cam.id = c.Member("id").Identifier();
    if (!ids.insert(cam.id).second) c.Member("id").Fail(StrCat("duplicate camera id ", Quote(cam.id)));
    cam.width = static_cast<int>(c.Member("width").IntegerInRange(16, 16384));
    cam.height = static_cast<int>(c.Member("height").IntegerInRange(16, 16384));
    auto& p = cam.intrinsics.params;
    p[CameraIntrinsics::kFx] = c.Member("fx").PositiveNumber();
    p[CameraIntrinsics::kFy] = c.Member("fy").PositiveNumber();
    p[CameraIntrinsics::kCx] = c.Member("cx").Number();
    p[CameraIntrinsics::kCy] = c.Member("cy").Number();
    const JsonValue d = c.Member("distortion");
    if (d.ArraySize() != 5) d.Fail(StrCat("expected 5 coefficients [k1, k2, p1, p2, k3], ", d.Got()));
    for (size_t k = 0; k < 5; ++k) p[CameraIntrinsics::kK1 + k] = d.Element(k).Number();
    const JsonValue pose = c.Member("world_from_camera");
    pose.ExpectOnlyKeys({"rotation_wxyz", "translation_m"});
    const JsonValue r = pose.Member("rotation_wxyz");
    const JsonValue t = pose.Member("translation_m");
    if (r.ArraySize() != 4) r.Fail(StrCat("expected a quaternion [w, x, y, z], ", r.Got()));
    if (t.ArraySize() != 3) t.Fail(StrCat("expected [x, y, z] in metres, ", t.Got()));
    Eigen::Quaterniond q(r.Element(0).Number(), r.Element(1).Number(), r.Element(2).Number(),
                         r.Element(3).Number());
    if (std::abs(q.norm() - 1.0) > 1e-6) {
      r.Fail(StrCat("expected a unit quaternion, its norm is ", q.norm()));
    }
    cam.world_from_camera.rotation = q.normalized();
    cam.world_from_camera.translation =
        Eigen::Vector3d(t.Element(0).Number(), t.Element(1).Number(), t.Element(2).Number());
    if (const auto rms = c.FindMember("rms_px")) cc.rms_px = rms->NumberInRange(0, 1e6);
    if (const auto views = c.FindMember("views")) {
      for (size_t v = 0; v < views->ArraySize(); ++v) {
        const JsonValue e = views->Element(v);
        e.ExpectOnlyKeys({"view", "rms_px"});
        cc.views.push_back({e.Member("view").String(), e.Member("rms_px").NumberInRange(0, 1e6)});
      }
    }
    if (const auto sd = c.FindMember("intrinsics_sd")) {
      sd->ExpectOnlyKeys({"fx", "fy", "cx", "cy", "distortion"});
      std::array<double, CameraIntrinsics::kNumParams> v{};
      v[CameraIntrinsics::kFx] = sd->Member("fx").NumberInRange(0, 1e6);
      v[CameraIntrinsics::kFy] = sd->Member("fy").NumberInRange(0, 1e6);
      v[CameraIntrinsics::kCx] = sd->Member("cx").NumberInRange(0, 1e6);
      v[CameraIntrinsics::kCy] = sd->Member("cy").NumberInRange(0, 1e6);
      const JsonValue dd = sd->Member("distortion");
      if (dd.ArraySize() != 5) dd.Fail(StrCat("expected 5 deviations [k1, k2, p1, p2, k3], ", dd.Got()));
      for (size_t k = 0; k < 5; ++k) v[CameraIntrinsics::kK1 + k] = dd.Element(k).NumberInRange(0, 1e6);
      cc.intrinsics_sd = v;
    }
    calibration.cameras.push_back(cc);
  }
  return calibration;
}

}  // namespace facework
