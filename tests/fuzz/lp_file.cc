// .lp light files (count, then `photo x y z` lines).
#include "core/lights/lp_file.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  static glint::fuzz::ScratchFile file(".lp");
  const std::string& path = file.Write(data, size);
  glint::fuzz::ExpectOnlyInputErrors("lp_file", [&] {
    for (const glint::LightSpec& l : glint::ReadLpFile(path))
      GLINT_CHECK(l.dir_rti.allFinite() && std::abs(l.dir_rti.norm() - 1) < 1e-6, "a direction not unit");
  });
  return 0;
}
