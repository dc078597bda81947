// scene.json (glintd --demo-scene, `glint simulate`): parsed only (nothing is rendered).
#include "proto/scene_json.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  glint::fuzz::ExpectOnlyInputErrors("scene_json", [&] {
    const auto j = glint::proto::ParseJson(glint::fuzz::AsString(data, size), "scene");
    glint::proto::SceneFromJson(j, "/fuzz", "scene");
  });
  return 0;
}
