# Tests of server/camera: one binary per source file.
glint_add_test(camera_device_test SRCS camera_device_test.cc DEPS glint_cameras)
glint_add_test(frame_convert_test SRCS frame_convert_test.cc DEPS glint_cameras)
glint_add_test(sim_camera_test SRCS sim_camera_test.cc DEPS glint_cameras glint_sim)
# Against Aravis' fake GigE camera on 127.0.0.1: the fake binds the fixed GVCP port
