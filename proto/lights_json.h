#pragma once
#include <string>
#include <vector>

#include "core/lights/lights.h"
#include "proto/strict_json.h"

namespace glint::proto {

// {"version": 1, "lights": [{"photo": "photos/0000.png", "direction": [x, y, z],
//   "intensity"?: 1.0, "color"?: [r, g, b]}, ...]}
// Directions in the RTI frame (as .lp files); photo paths relative to `base_dir`.
std::vector<LightSpec> LightsFromJson(const Json& j, const std::string& base_dir, const std::string& what);
Json LightsToJson(const std::vector<LightSpec>& lights, const std::string& base_dir);

// Reads a light file by extension: .lp (RTI) or .json.
std::vector<LightSpec> ReadLightsFile(const std::string& path);
void WriteLightsJsonFile(const std::string& path, const std::vector<LightSpec>& lights);

}  // namespace glint::proto
