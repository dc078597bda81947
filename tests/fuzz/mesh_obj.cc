// OBJ meshes (as PUT .../mesh?format=obj and `glint fit --mesh x.obj` read them).
#include "core/mesh/mesh_io.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static glint::fuzz::ScratchFile file(".obj");
  const std::string& path = file.Write(data, size);
  glint::fuzz::ExpectOnlyInputErrors("mesh_obj", [&] {
    glint::MeshReport report;
    const glint::Mesh mesh = glint::ReadMesh(path, &report);
    GLINT_CHECK(mesh.valid.size() == std::size_t(mesh.NumVertices()));
  });
  return 0;
}
