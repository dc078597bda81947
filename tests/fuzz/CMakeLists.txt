# Fuzz targets, one per parser (tests/fuzz/fuzz_target.h). With -DGLINT_FUZZ=ON (clang,
# scripts/fuzz.sh) each links libFuzzer; otherwise each runs over its seed corpus
# (corpus/NAME) and the crashers kept as regressions (crashers/NAME) as a ctest test.
set(GLINT_FUZZ_TARGETS mesh_ply mesh_obj lp_file lights_json camera_json scene_json color_json api_json photo_decode)
set(fuzz_deps_mesh_ply glint_mesh)
set(fuzz_deps_mesh_obj glint_mesh)
set(fuzz_deps_lp_file glint_lights)
set(fuzz_deps_lights_json glint_proto)
set(fuzz_deps_camera_json glint_proto)
set(fuzz_deps_scene_json glint_proto)
set(fuzz_deps_color_json glint_proto)
set(fuzz_deps_api_json glint_proto)
set(fuzz_deps_photo_decode glint_photo)
foreach(t IN LISTS GLINT_FUZZ_TARGETS)
  if(GLINT_FUZZ)
    add_executable(fuzz_${t} ${t}.cc)
    target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer)
  else()
    add_executable(fuzz_${t} ${t}.cc replay_main.cc)
    add_test(NAME fuzz.${t}.corpus
             COMMAND fuzz_${t} ${CMAKE_CURRENT_SOURCE_DIR}/corpus/${t} ${CMAKE_CURRENT_SOURCE_DIR}/crashers/${t})
    set_tests_properties(fuzz.${t}.corpus PROPERTIES LABELS "fuzz_corpus;fuzz_${t}"
                         ENVIRONMENT "OPENCV_IO_MAX_IMAGE_PIXELS=4000000" TIMEOUT 300)
  endif()
  target_link_libraries(fuzz_${t} PRIVATE ${fuzz_deps_${t}})
endforeach()
