# Tests of server/camera: one binary per source file.
glint_add_test(camera_device_test SRCS camera_device_test.cc DEPS glint_cameras)
glint_add_test(frame_convert_test SRCS frame_convert_test.cc DEPS glint_cameras)
glint_add_test(sim_camera_test SRCS sim_camera_test.cc DEPS glint_cameras glint_sim)
glint_add_test(v4l2_camera_test SRCS v4l2_camera_test.cc DEPS glint_cameras)
# Against Aravis' fake GigE camera on 127.0.0.1: the fake binds the fixed GVCP port
# 3956, so every test using it holds the resource lock "gige_fake_camera".
add_executable(aravis_camera_test aravis_camera_test.cc)
target_link_libraries(aravis_camera_test PRIVATE glint_cameras PkgConfig::ARAVIS GTest::gtest GTest::gtest_main)
gtest_discover_tests(aravis_camera_test DISCOVERY_TIMEOUT 60
  PROPERTIES RESOURCE_LOCK gige_fake_camera TIMEOUT 120)
