// camera.json (PUT .../camera, POST /sessions' "camera"): parsed, and what parses
// serialises and reads back with the same size.
#include <optional>

#include "proto/camera_json.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<glint::Camera> cam;
  glint::fuzz::ExpectOnlyInputErrors("camera_json", [&] {
    cam = glint::proto::CameraFromJson(glint::proto::ParseJson(glint::fuzz::AsString(data, size), "camera"), "camera");
  });
  if (!cam) return 0;
  glint::fuzz::MustSucceed("camera_json", [&] {
    const std::string text = glint::proto::CameraToJson(*cam).dump();
    const glint::Camera again = glint::proto::CameraFromJson(glint::proto::ParseJson(text, "written"), "written");
    GLINT_CHECK(again.width == cam->width && again.height == cam->height, "the round trip changed the size");
  });
  return 0;
}
