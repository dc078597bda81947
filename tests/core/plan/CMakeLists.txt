glint_add_test(coverage_test SRCS coverage_test.cc DEPS glint_plan glint_sim)
glint_add_test(next_light_test SRCS next_light_test.cc DEPS glint_plan glint_sim)
