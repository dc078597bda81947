glint_add_test(camera_test SRCS camera_test.cc DEPS glint_camera)
