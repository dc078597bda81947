glint_add_test(phong_test SRCS phong_test.cc DEPS glint_model)
# The Jacobian against ceres::Jet (header-only use of Ceres).
if(TARGET Ceres::ceres)
  glint_add_test(phong_jacobian_test SRCS phong_jacobian_test.cc DEPS glint_model Ceres::ceres)
else()
  message(STATUS "Ceres not found: phong_jacobian_test (the Jacobian against ceres::Jet) is not built")
endif()
