#include "proto/demo_scene.h"

#include <gtest/gtest.h>

#include "proto/scene_json.h"

namespace glint::proto {
namespace {

TEST(DemoScene, ParsesAsAScene) {
  const Scene scene = SceneFromJson(ParseJson(DemoSceneJson(), "demo scene"), "", "demo scene");
  EXPECT_EQ(scene.mesh.builtin, BuiltinMesh::kBumpySphere);
  EXPECT_EQ(scene.camera.width, 480);
  EXPECT_TRUE(scene.effects.specular);
  EXPECT_TRUE(scene.effects.cast_shadows);
}

}  // namespace
}  // namespace glint::proto
