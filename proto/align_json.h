#pragma once
// Clicked pairs and alignment reports as strict JSON.
//   pairs.json: {"version": 1, "pairs": [{"vertex": 812, "pixel": [x, y]},
//                                        {"point": [x, y, z], "pixel": [x, y]}, ...]}
// Each pair names a mesh vertex (index in the file's order) or a world point, never
// both; pixels use the camera convention (integer = pixel centre). Unknown keys are errors.
#include <vector>

#include "core/align/align.h"
#include "proto/strict_json.h"

namespace glint::proto {

std::vector<ClickedPair> PairsFromJson(const Json& j, const std::string& what = "pairs");
Json PairsToJson(const std::vector<ClickedPair>& pairs);
std::vector<ClickedPair> ReadPairsFile(const std::string& path);
void WritePairsFile(const std::string& path, const std::vector<ClickedPair>& pairs);

// {"version": 1, "camera": {...}, "camera_from_clicks": {...}, "focal_estimated",
//  "mutual_information": {"clicks", "final"}, "reprojection_rms_px": {"clicks", "final"},
//  "pairs": [{"residual_clicks_px", "loo_residual_px", "residual_final_px", "outlier"}],
//  "renderer", "evaluations", "levels": [{"width", "height", "mi_start", "mi_end", "evaluations"}]}
Json AlignResultToJson(const AlignResult& result);

}  // namespace glint::proto
