# Tests of server/cli: the flag parser, and the subcommands end to end on a simulated capture.
glint_add_test(args_test SRCS args_test.cc DEPS glint_cli)
glint_add_test(commands_test SRCS commands_test.cc DEPS glint_cli glint_proto glint_fit glint_eval glint_sim)
glint_add_test(svg_plot_test SRCS svg_plot_test.cc DEPS glint_cli)
glint_add_test(bench_test SRCS bench_test.cc DEPS glint_cli)
glint_add_test(bench_ceres_test SRCS bench_ceres_test.cc DEPS glint_cli)
glint_add_test(rti_commands_test SRCS rti_commands_test.cc DEPS glint_cli glint_rti glint_proto glint_sim glint_lights)
glint_add_test(calibrate_test SRCS calibrate_test.cc DEPS glint_cli glint_proto glint_calib glint_sim)
glint_add_test(align_command_test SRCS align_test.cc DEPS glint_cli glint_proto glint_eval glint_sim)
