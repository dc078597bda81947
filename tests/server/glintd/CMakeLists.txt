# Tests of server/glintd: one file per source file, plus the program as a subprocess.
glint_add_test(glintd_options_test SRCS options_test.cc DEPS glint_glintd)
target_compile_definitions(glintd_options_test PRIVATE GLINT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
glint_add_test(glintd_auth_test SRCS auth_test.cc DEPS glint_glintd)
glint_add_test(glintd_store_test SRCS store_test.cc DEPS glint_glintd)
glint_add_test(glintd_photo_file_test SRCS photo_file_test.cc DEPS glint_glintd)
glint_add_test(glintd_tiff_file_test SRCS tiff_file_test.cc DEPS glint_glintd)
glint_add_test(glintd_shared_bytes_test SRCS shared_bytes_test.cc DEPS glint_glintd)
glint_add_test(glintd_events_test SRCS events_test.cc DEPS glint_glintd)
glint_add_test(glintd_body_cache_test SRCS body_cache_test.cc DEPS glint_glintd)
glint_add_test(glintd_counting_mutex_test SRCS counting_mutex_test.cc DEPS glint_glintd)
glint_add_test(glintd_metrics_test SRCS metrics_test.cc DEPS glint_glintd)
glint_add_test(glintd_capture_service_test SRCS capture_service_test.cc DEPS glint_glintd glint_proto)
glint_add_test(glintd_session_test SRCS session_test.cc DEPS glint_glintd glint_sim glint_mesh)
glint_add_test(glintd_server_test SRCS server_test.cc DEPS glint_glintd glint_sim glint_fit glint_mesh PkgConfig::HTTPLIB)
glint_add_test(glintd_main_test SRCS glintd_main_test.cc DEPS glint_glintd glint_sim glint_proto PkgConfig::HTTPLIB)
target_compile_definitions(glintd_main_test PRIVATE GLINTD_BINARY="$<TARGET_FILE:glintd>"
                           GLINT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
add_dependencies(glintd_main_test glintd)
# A full session with --camera aravis against Aravis' fake GigE camera on 127.0.0.1.
add_executable(glintd_aravis_session_test aravis_session_test.cc)
target_link_libraries(glintd_aravis_session_test PRIVATE glint_glintd glint_cameras glint_sim PkgConfig::ARAVIS
                      PkgConfig::HTTPLIB glint_test_support GTest::gtest GTest::gtest_main)
gtest_discover_tests(glintd_aravis_session_test DISCOVERY_TIMEOUT 60
  PROPERTIES LABELS glintd_aravis_session_test RESOURCE_LOCK gige_fake_camera TIMEOUT 180)
# The chrome sphere in the daemon: lights detected from captures, flagged photos, overrides.
glint_add_test(glintd_server_sphere_test SRCS server_sphere_test.cc DEPS glint_glintd glint_sim glint_calib PkgConfig::HTTPLIB)
# Mesh-to-photo alignment in the daemon: clicked pairs, the background job, overlay, adoption, restart.
glint_add_test(glintd_server_align_test SRCS server_align_test.cc DEPS glint_glintd glint_align glint_sim glint_proto PkgConfig::HTTPLIB)
# Exposure bracketing in the daemon: hdr settings, bracketed captures, their files, a restart.
glint_add_test(glintd_server_hdr_test SRCS server_hdr_test.cc DEPS glint_glintd glint_sim PkgConfig::HTTPLIB)
# Bad input over HTTP: invalid UTF-8, numbers out of range, echoed values; 4xx, never 500.
glint_add_test(glintd_server_bad_input_test SRCS server_bad_input_test.cc DEPS glint_glintd glint_sim PkgConfig::HTTPLIB)
# glintd and Aravis' standalone fake GigE camera (arv-fake-gv-camera-0.8), both subprocesses.
find_program(ARV_FAKE_GV_CAMERA arv-fake-gv-camera-0.8)
if(NOT ARV_FAKE_GV_CAMERA)
  set(ARV_FAKE_GV_CAMERA /usr/bin/arv-fake-gv-camera-0.8)  # the test skips when it is missing
endif()
add_executable(glintd_standalone_gige_test standalone_gige_test.cc)
target_link_libraries(glintd_standalone_gige_test PRIVATE glint_cameras glint_proto glint_sim glint_test_support PkgConfig::HTTPLIB
                      ${OpenCV_LIBS} GTest::gtest GTest::gtest_main)
target_compile_definitions(glintd_standalone_gige_test PRIVATE GLINTD_BINARY="$<TARGET_FILE:glintd>"
                           ARV_FAKE_GV_CAMERA="${ARV_FAKE_GV_CAMERA}")
add_dependencies(glintd_standalone_gige_test glintd)
gtest_discover_tests(glintd_standalone_gige_test DISCOVERY_TIMEOUT 60
  PROPERTIES RESOURCE_LOCK gige_fake_camera TIMEOUT 300)
# Security basics over HTTP: tokens never echoed or logged, per-route body limits, stalled
# clients dropped, GET /api/v1/auth, the event stream's ticket.
glint_add_test(glintd_server_security_test SRCS server_security_test.cc DEPS glint_glintd glint_sim PkgConfig::HTTPLIB)
# GET .../model.glb: the glTF export over HTTP.
glint_add_test(glintd_server_gltf_test SRCS server_gltf_test.cc DEPS glint_glintd glint_proto PkgConfig::HTTPLIB)
# Real answers of a glintd session validated against proto/openapi.json's schemas
# (python3-jsonschema); skipped, saying why, without python3 or jsonschema.
find_program(GLINT_PYTHON3 python3)
if(GLINT_PYTHON3)
  add_test(NAME glintd_openapi_responses_test
    COMMAND sh -c "\"$0\" -c 'import jsonschema' 2>/dev/null || { echo 'SKIPPED: python3-jsonschema is not installed'; exit 77; }; exec \"$0\" \"$@\""
      ${GLINT_PYTHON3} ${CMAKE_CURRENT_SOURCE_DIR}/openapi_responses_test.py
      --glintd $<TARGET_FILE:glintd> --openapi ${PROJECT_SOURCE_DIR}/proto/openapi.json
      --scene ${PROJECT_SOURCE_DIR}/tests/web/scene.json)
else()
  add_test(NAME glintd_openapi_responses_test COMMAND sh -c "echo 'SKIPPED: python3 is not installed'; exit 77")
endif()
set_tests_properties(glintd_openapi_responses_test PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# A fixed dome in the daemon: the dome from a .dome file, captures and uploads by lamp
# number, suggestions as lamps, the same fit as explicit lights, a restart, bad lamp numbers.
glint_add_test(glintd_server_dome_test SRCS server_dome_test.cc DEPS glint_glintd glint_proto PkgConfig::HTTPLIB)
