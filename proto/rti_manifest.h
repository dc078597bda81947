#pragma once
// manifest.json beside the image-space model's maps (core/rti/maps_io.h): what a
// viewer needs to relight them, including the formula.
#include "core/rti/maps_io.h"
#include "proto/strict_json.h"

namespace glint::proto {

Json RtiManifestToJson(const RtiMapsInfo& info);

}  // namespace glint::proto
