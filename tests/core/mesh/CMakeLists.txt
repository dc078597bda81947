glint_add_test(mesh_test SRCS mesh_test.cc DEPS glint_mesh)
glint_add_test(mesh_io_test SRCS mesh_io_test.cc DEPS glint_mesh)
