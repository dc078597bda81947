#pragma once
// The built-in demo scene: `glint demo` simulates and fits it, and glintd's simulated
// camera renders it (a session created with "source": "demo" uses its mesh and camera).
namespace glint::proto {

// The scene file text (README "Scene files").
const char* DemoSceneJson();

}  // namespace glint::proto
