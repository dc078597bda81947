include(GoogleTest)
add_library(glint_test_support INTERFACE)
