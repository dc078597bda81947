# Tests of core/eval.
glint_add_test(compare_test SRCS compare_test.cc DEPS glint_eval)
glint_add_test(plan_eval_test SRCS plan_eval_test.cc DEPS glint_eval)
glint_add_test(align_eval_test SRCS align_eval_test.cc DEPS glint_eval)
glint_add_test(mesh_holdout_test SRCS mesh_holdout_test.cc DEPS glint_eval glint_render glint_fit)
