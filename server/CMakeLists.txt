# server: the daemon, camera drivers, HTTP and the command line.
glint_add_library(glint_cli
  SRCS cli/args.cc cli/commands.cc cli/rti_commands.cc cli/svg_plot.cc cli/bench.cc cli/bench_latency.cc cli/bench_ceres.cc cli/bench_accuracy.cc cli/calibrate.cc cli/align.cc
  PUBLIC_DEPS glint_util
  PRIVATE_DEPS glint_rti glint_calib glint_align glint_fit glint_gpu glint_sim glint_eval glint_plan glint_render glint_proto Ceres::ceres)

add_executable(glint cli/glint_main.cc)
target_link_libraries(glint PRIVATE glint_cli)
