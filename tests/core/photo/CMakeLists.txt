glint_add_test(photo_test SRCS photo_test.cc DEPS glint_photo)
