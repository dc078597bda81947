#pragma once
#include "core/camera/camera.h"
#include "proto/strict_json.h"

namespace glint::proto {

// {"model": "pinhole", "width", "height", "fx", "fy", "cx", "cy", "cam_from_world": [16, row-major]}
// {"model": "orthographic", "width", "height", "pixels_per_unit", "cx"?, "cy"?, "cam_from_world"}
// Unknown keys are errors; the camera is Check()ed.
Camera CameraFromJson(const Json& j, const std::string& what = "camera");
Json CameraToJson(const Camera& camera);
Camera ReadCameraFile(const std::string& path);
void WriteCameraFile(const std::string& path, const Camera& camera);

}  // namespace glint::proto
