glint_add_test(phong_test SRCS phong_test.cc DEPS glint_model)
