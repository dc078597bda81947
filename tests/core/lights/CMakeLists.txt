glint_add_test(lights_test SRCS lights_test.cc DEPS glint_lights)
glint_add_test(lp_file_test SRCS lp_file_test.cc DEPS glint_lights)
