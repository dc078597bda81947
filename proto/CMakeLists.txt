# proto: file and API message types and their strict JSON (nlohmann-json).
glint_add_library(glint_proto
  SRCS strict_json.cc camera_json.cc lights_json.cc scene_json.cc model_json.cc rti_manifest.cc color_correction_json.cc align_json.cc
  PUBLIC_DEPS glint_camera glint_lights glint_sim glint_fit glint_rti glint_calib glint_align nlohmann_json::nlohmann_json)
