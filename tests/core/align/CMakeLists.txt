# Tests of core/align: one binary per source file.
glint_add_test(correspondences_test SRCS correspondences_test.cc DEPS glint_align)
glint_add_test(mutual_information_test SRCS mutual_information_test.cc DEPS glint_align)
glint_add_test(align_render_test SRCS align_render_test.cc DEPS glint_align glint_sim)
glint_add_test(nelder_mead_test SRCS nelder_mead_test.cc DEPS glint_align)
glint_add_test(refine_test SRCS refine_test.cc DEPS glint_align glint_sim glint_eval)
glint_add_test(overlay_test SRCS overlay_test.cc DEPS glint_align glint_sim)
glint_add_test(align_test SRCS align_test.cc DEPS glint_align glint_sim)
