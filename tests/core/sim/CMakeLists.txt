# Tests of core/sim: one binary per source file.
glint_add_test(scene_test SRCS scene_test.cc DEPS glint_sim)
glint_add_test(builtin_meshes_test SRCS builtin_meshes_test.cc DEPS glint_sim)
glint_add_test(materials_test SRCS materials_test.cc DEPS glint_sim)
glint_add_test(effects_test SRCS effects_test.cc DEPS glint_sim)
glint_add_test(simulator_test SRCS simulator_test.cc DEPS glint_sim)
glint_add_test(synthetic_samples_test SRCS synthetic_samples_test.cc DEPS glint_sim)
glint_add_test(depth_relief_test SRCS depth_relief_test.cc DEPS glint_sim)
