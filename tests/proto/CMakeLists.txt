# Tests of proto: strict JSON and the file/API message types.
glint_add_test(strict_json_test SRCS strict_json_test.cc DEPS glint_proto)
glint_add_test(camera_json_test SRCS camera_json_test.cc DEPS glint_proto)
glint_add_test(lights_json_test SRCS lights_json_test.cc DEPS glint_proto)
glint_add_test(scene_json_test SRCS scene_json_test.cc DEPS glint_proto)
glint_add_test(model_json_test SRCS model_json_test.cc DEPS glint_proto)
glint_add_test(api_json_test SRCS api_json_test.cc DEPS glint_proto)
glint_add_test(demo_scene_test SRCS demo_scene_test.cc DEPS glint_proto)
