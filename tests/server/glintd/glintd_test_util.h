#pragma once
// Shared by glintd's tests: a small demo scene (642 vertices, 96x96 pixels, so a full
// session fits in seconds), temporary data folders, tokens and request helpers.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <string>
#include <unistd.h>

#include <opencv2/imgcodecs.hpp>

#include "core/sim/simulator.h"
#include "proto/scene_json.h"
#include "proto/strict_json.h"
// After Eigen: httplib.h pulls in <resolv.h>, whose _res macro breaks Eigen's headers.
#include <httplib.h>

namespace glint::glintd::testing {

inline const char* kViewerToken = "viewer-token-0123456789";
inline const char* kOperatorToken = "operator-token-0123456789";
inline const char* kAdminToken = "admin-token-0123456789";

inline const char* SmallSceneJson() {
  return R"({
  "version": 1,
  "seed": 11,
  "mesh": {"builtin": "bumpy_sphere", "subdivisions": 3, "radius": 1.0},
  "material": {"type": "patches", "axis": "y", "bands": 2, "materials": [
    {"kd": 0.7, "color": [1.0, 0.55, 0.35], "ks": 0.4, "shininess": 40},
    {"kd": 0.5, "color": [0.4, 0.7, 1.0], "ks": 0.3, "shininess": 20}]},
  "camera": {"width": 96, "height": 96, "hfov_deg": 30},
  "lights": {"pattern": "spiral", "count": 12, "min_elevation_deg": 15},
  "effects": {"cast_shadows": {}, "specular": {}, "sensor_noise": {"read_sigma": 0.005},
              "quantization": {"bits": 16}}
})";
}

inline Scene SmallScene() { return proto::SceneFromJson(proto::ParseJson(SmallSceneJson(), "scene"), "", "scene"); }

// A fresh folder under the temp dir, removed at destruction.
struct TempDir {
  explicit TempDir(const std::string& tag) {
    path = (std::filesystem::temp_directory_path() / ("glintd-" + tag + "-" + std::to_string(::getpid()))).string();
    std::filesystem::remove_all(path);
    std::filesystem::create_directories(path);
  }
  ~TempDir() { std::filesystem::remove_all(path); }
  std::string File(const std::string& name) const { return path + "/" + name; }
  std::string path;
};

inline void WriteText(const std::string& path, const std::string& text) {
  std::ofstream out(path, std::ios::binary);
  out << text;
}

inline httplib::Headers Bearer(const char* token) { return {{"Authorization", std::string("Bearer ") + token}}; }

inline proto::Json JsonOf(const httplib::Result& r) {
  EXPECT_TRUE(r) << "no response";
  if (!r) return proto::Json();
  return proto::Json::parse(r->body, nullptr, false);
}

// The error code of an error answer ("" when the body is not one).
inline std::string ErrorCode(const httplib::Result& r) {
  const proto::Json j = JsonOf(r);
  if (!j.is_object() || !j.contains("error")) return "";
  return j["error"].value("code", "");
}
inline std::string ErrorMessage(const httplib::Result& r) {
  const proto::Json j = JsonOf(r);
  if (!j.is_object() || !j.contains("error")) return "";
  return j["error"].value("message", "");
}

inline std::string PngBytes(const cv::Mat& image) {
  std::vector<uchar> buf;
  cv::imencode(".png", image, buf);
  return std::string(buf.begin(), buf.end());
}

inline std::string LightParam(const Eigen::Vector3d& d) {
  return std::to_string(d.x()) + "," + std::to_string(d.y()) + "," + std::to_string(d.z());
}

}  // namespace glint::glintd::testing
