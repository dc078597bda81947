glint_add_test(live_fit_test SRCS live_fit_test.cc DEPS glint_live glint_test_support)
