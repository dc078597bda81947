glint_add_test(raster_test SRCS raster_test.cc DEPS glint_render)
glint_add_test(shadow_map_test SRCS shadow_map_test.cc DEPS glint_render)
glint_add_test(renderer_test SRCS renderer_test.cc DEPS glint_render)
