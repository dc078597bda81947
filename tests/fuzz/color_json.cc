// Colour-correction files (`glint calibrate-color` writes them, `--color` reads them):
// parsed, and what parses serialises and reads back.
#include <optional>

#include "proto/color_correction_json.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<glint::proto::ColorCorrectionFile> file;
  glint::fuzz::ExpectOnlyInputErrors("color_json", [&] {
    file = glint::proto::ColorCorrectionFromJson(glint::proto::ParseJson(glint::fuzz::AsString(data, size), "color"),
                                                 "color");
  });
  if (!file) return 0;
  glint::fuzz::MustSucceed("color_json", [&] {
    const std::string text = glint::proto::ColorCorrectionToJson(*file).dump();
    glint::proto::ColorCorrectionFromJson(glint::proto::ParseJson(text, "written"), "written");
  });
  return 0;
}
