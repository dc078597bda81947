glint_add_test(recovery_test SRCS recovery_test.cc DEPS glint_fit glint_sim glint_eval)
glint_add_test(align_recovery_test SRCS align_recovery_test.cc DEPS glint_eval glint_align)
