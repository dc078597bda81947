#pragma once
#include <vector>

#include "core/fit/shared_lobes.h"
#include "core/fit/vertex_model.h"
#include "proto/strict_json.h"

namespace glint::proto {

// The fitted model as JSON, one array per field over the vertices:
// {"format": "glint-model", "version": 1, "num_vertices": N, "kd": [...], ...}.
// A parameter the data do not determine is null (the PLY holds a finite value and
// the `determined` bits instead). "display" holds the values every view and export
// renders with (inherited ones included, so nothing seen is black), "determined_bits"
// names the bits, and with the shared model `shared` gives its materials and each
// vertex's material ("materials", "material": -1 for none).
Json ModelToJson(const std::vector<VertexModel>& model, const SharedLobeFit* shared = nullptr);
// The shared model's materials alone: [{"shininess", "log_shininess_sigma", "ks",
// "num_vertices", "num_evidence_vertices", "determined"}, ...].
Json SharedMaterialsToJson(const SharedLobeFit& shared);

}  // namespace glint::proto
