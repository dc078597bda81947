#pragma once
#include <vector>

#include "core/fit/vertex_model.h"
#include "proto/strict_json.h"

namespace glint::proto {

// The fitted model as JSON, one array per field over the vertices:
// {"format": "glint-model", "version": 1, "num_vertices": N, "kd": [...], ...}.
// A parameter the data do not determine is null (the PLY holds a finite value and
// the `determined` bits instead).
Json ModelToJson(const std::vector<VertexModel>& model);

}  // namespace glint::proto
