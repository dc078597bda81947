glint_add_test(parallel_test SRCS parallel_test.cc DEPS glint_util)
glint_add_test(color_test SRCS color_test.cc DEPS glint_util)
glint_add_test(error_test SRCS error_test.cc DEPS glint_util)
glint_add_test(data_dir_test SRCS data_dir_test.cc DEPS glint_util)
