# server: the daemon, camera drivers, HTTP and the command lines.
# cpp-httplib (a compiled library in Debian, found through pkg-config): glintd's HTTP, and
# the HTTP client of `glint-bench bench-daemon`.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)

# What glint, glint-bench and glintd share (server/common): the flag declarations on
# CLI11, process settings, the version (from project()).
configure_file(common/version.h.in ${PROJECT_BINARY_DIR}/generated/server/common/version.h @ONLY)
glint_add_library(glint_common
  SRCS common/flags.cc common/process.cc common/program.cc
  PUBLIC_DEPS glint_util
  PRIVATE_DEPS CLI11::CLI11)
target_include_directories(glint_common PUBLIC ${PROJECT_BINARY_DIR}/generated)

# The user's commands (glint).
glint_add_library(glint_cli
  SRCS cli/commands.cc cli/rti_commands.cc cli/evaluate_mesh.cc cli/svg_plot.cc cli/calibrate.cc cli/align.cc
       cli/glint_program.cc cli/export.cc
  PUBLIC_DEPS glint_util glint_common
  PRIVATE_DEPS glint_rti glint_calib glint_align glint_fit glint_gpu glint_sim glint_eval glint_plan glint_render glint_proto)
add_executable(glint cli/glint_main.cc)
target_link_libraries(glint PRIVATE glint_cli glint_common)

# The benchmarks (glint-bench; `glint bench-...` runs it from beside the glint binary).
set(GLINT_BENCH_SRCS cli/bench.cc cli/bench_latency.cc cli/bench_memory.cc cli/bench_accuracy.cc cli/bench_sample.cc
    cli/bench_daemon.cc cli/bench_align.cc cli/bench_program.cc)
set(GLINT_BENCH_DEPS glint_cameras PkgConfig::HTTPLIB glint_cli glint_align glint_fit glint_gpu glint_sim glint_eval glint_plan
    glint_render glint_proto)
if(Ceres_FOUND)
  list(APPEND GLINT_BENCH_SRCS cli/bench_ceres.cc)
  list(APPEND GLINT_BENCH_DEPS Ceres::ceres)
endif()
glint_add_library(glint_bench
  SRCS ${GLINT_BENCH_SRCS}
  PUBLIC_DEPS glint_util glint_common
  PRIVATE_DEPS ${GLINT_BENCH_DEPS})
if(Ceres_FOUND)
  target_compile_definitions(glint_bench PUBLIC GLINT_HAVE_CERES)
endif()
add_executable(glint-bench cli/bench_main.cc)
target_link_libraries(glint-bench PRIVATE glint_bench glint_common)
add_dependencies(glint glint-bench)  # `glint bench-...` runs the glint-bench beside it

# The camera seam of glintd (server/camera): simulated, Aravis (GigE/USB3 Vision), V4L2.
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET GLOBAL aravis-0.8)  # GLOBAL: tests link it too
glint_add_library(glint_cameras
  SRCS camera/camera_device.cc camera/frame_convert.cc camera/sim_camera.cc camera/aravis_camera.cc
       camera/v4l2_camera.cc camera/bracket.cc
  PUBLIC_DEPS glint_sim glint_hdr ${OpenCV_LIBS}
  PRIVATE_DEPS glint_util glint_lights PkgConfig::ARAVIS)

# glintd: the capture daemon (server/glintd): HTTP with cpp-httplib, SHA-256 and
# constant-time compares from OpenSSL.
find_package(OpenSSL REQUIRED)
glint_add_library(glint_glintd
  SRCS glintd/options.cc glintd/auth.cc glintd/store.cc glintd/events.cc glintd/metrics.cc
       glintd/capture_service.cc glintd/decode_queue.cc glintd/photo_file.cc glintd/session.cc glintd/align_service.cc glintd/server.cc glintd/tiff_file.cc glintd/shared_bytes.cc glintd/request_deadline.cc
       glintd/body_cache.cc glintd/handler_util.cc glintd/routes_system.cc glintd/routes_sessions.cc glintd/routes_photos.cc
       glintd/routes_fit.cc glintd/routes_align.cc glintd/routes_camera.cc
  PUBLIC_DEPS glint_proto glint_live glint_cameras glint_plan glint_photo glint_common
  PRIVATE_DEPS glint_gpu glint_align glint_render glint_fit glint_sim glint_mesh PkgConfig::HTTPLIB OpenSSL::Crypto)
add_executable(glintd glintd/glintd_main.cc)
target_link_libraries(glintd PRIVATE glint_glintd glint_common)
