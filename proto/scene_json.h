#pragma once
#include <string>

#include "core/sim/scene.h"
#include "core/sim/simulator.h"
#include "proto/strict_json.h"

namespace glint::proto {

// The simulator's scene file; see README "Scene files". Unknown keys and unknown
// effect names are errors. Relative mesh/csv paths resolve against `base_dir`.
Scene SceneFromJson(const Json& j, const std::string& base_dir, const std::string& what = "scene");
Scene ReadSceneFile(const std::string& path);

// Placement truth of the calibration objects (chrome sphere, chart) as JSON.
Json CaptureTruthToJson(const SimulatedCapture& capture);

}  // namespace glint::proto
