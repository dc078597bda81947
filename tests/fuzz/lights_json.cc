// lights.json (the JSON light file): parsed, and what parses writes and reads back.
#include <optional>

#include "proto/lights_json.h"
#include "tests/fuzz/fuzz_target.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  std::optional<std::vector<glint::LightSpec>> lights;
  glint::fuzz::ExpectOnlyInputErrors("lights_json", [&] {
    lights = glint::proto::LightsFromJson(glint::proto::ParseJson(glint::fuzz::AsString(data, size), "lights"),
                                          "/fuzz", "lights");
  });
  if (!lights) return 0;
  glint::fuzz::MustSucceed("lights_json", [&] {
    const std::string text = glint::proto::LightsToJson(*lights, "/fuzz").dump();
    const auto again = glint::proto::LightsFromJson(glint::proto::ParseJson(text, "written"), "/fuzz", "written");
    GLINT_CHECK(again.size() == lights->size(), "the round trip lost lights");
  });
  return 0;
}
