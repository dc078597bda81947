glint_add_test(recovery_test SRCS recovery_test.cc DEPS glint_fit glint_sim glint_eval)
glint_add_test(align_recovery_test SRCS align_recovery_test.cc DEPS glint_eval glint_align)
glint_add_test(docs_links_test SRCS docs_links_test.cc)
target_compile_definitions(docs_links_test PRIVATE GLINT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
