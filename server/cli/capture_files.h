#pragma once
// What the mesh commands (`glint fit`, `suggest`, `demo`, `evaluate --mesh`) load and
// parse alike (defined in server/cli/commands.cc).
#include <ostream>
#include <string>
#include <vector>

#include "core/camera/camera.h"
#include "core/fit/fit_backend.h"
#include "core/lights/lights.h"
#include "core/mesh/mesh.h"
#include "core/photo/photo.h"

namespace glint::cli {

// A capture's files: the mesh (read and cleaned, its size and cleaning report printed
// to `err`), the camera and the lights (.lp or .json). InputError when one cannot be
// read or the light file lists no photo.
struct CaptureFiles {
  Mesh mesh;
  Camera camera;
  std::vector<LightSpec> lights;
};
CaptureFiles LoadCaptureFiles(const std::string& mesh_path, const std::string& camera_path,
                              const std::string& lights_path, std::ostream& err);

}  // namespace glint::cli
