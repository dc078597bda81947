# Tests of core/rti: image-space fits, photometric stereo, the PTM baseline, leave-one-out.
glint_add_test(rti_stack_test SRCS rti_stack_test.cc DEPS glint_rti glint_lights)
glint_add_test(image_grid_test SRCS image_grid_test.cc DEPS glint_rti)
glint_add_test(normal_maps_test SRCS normal_maps_test.cc DEPS glint_rti)
glint_add_test(photometric_stereo_test SRCS photometric_stereo_test.cc DEPS glint_rti glint_sim)
glint_add_test(image_fit_test SRCS image_fit_test.cc DEPS glint_rti glint_sim)
glint_add_test(ptm_test SRCS ptm_test.cc DEPS glint_rti glint_sim)
glint_add_test(holdout_test SRCS holdout_test.cc DEPS glint_rti glint_sim glint_lights)
glint_add_test(maps_io_test SRCS maps_io_test.cc DEPS glint_rti glint_sim)
