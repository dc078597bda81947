glint_add_test(gl_fitter_test SRCS gl_fitter_test.cc DEPS glint_gpu glint_sim)
glint_add_test(gl_backend_test SRCS gl_backend_test.cc DEPS glint_gpu glint_sim)
glint_add_test(gl_align_renderer_test SRCS gl_align_renderer_test.cc DEPS glint_gpu glint_sim)
glint_add_test(gl_sampler_test SRCS gl_sampler_test.cc DEPS glint_gpu glint_sim)
