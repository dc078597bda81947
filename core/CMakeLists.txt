# core: geometry, calibration, fitting, coverage, simulation.
# No HTTP, JSON, camera-driver or GL headers here (GL lives under core/gpu only).
glint_add_library(glint_util
  SRCS util/parallel.cc
  PUBLIC_DEPS Threads::Threads)

glint_add_library(glint_mesh
  SRCS mesh/mesh.cc mesh/mesh_io.cc
  PUBLIC_DEPS Eigen3::Eigen glint_util
  PRIVATE_DEPS OpenMeshCore)

glint_add_library(glint_camera
  SRCS camera/camera.cc
  PUBLIC_DEPS Eigen3::Eigen glint_util)

glint_add_library(glint_photo
  SRCS photo/photo.cc
  PUBLIC_DEPS Eigen3::Eigen glint_util ${OpenCV_LIBS})
target_include_directories(glint_photo SYSTEM PUBLIC ${OpenCV_INCLUDE_DIRS})

glint_add_library(glint_lights
  SRCS lights/lights.cc lights/lp_file.cc
  PUBLIC_DEPS Eigen3::Eigen glint_camera glint_util)

glint_add_library(glint_model
  SRCS model/phong.cc
  PUBLIC_DEPS Eigen3::Eigen)

glint_add_library(glint_render
  SRCS render/raster.cc render/shadow_map.cc render/renderer.cc
  PUBLIC_DEPS glint_mesh glint_camera glint_model glint_photo glint_util)

glint_add_library(glint_fit
  SRCS fit/samples.cc fit/sampler.cc fit/seed_fit.cc fit/robust_fit.cc fit/vertex_model.cc fit/fitter.cc
  PUBLIC_DEPS glint_mesh glint_camera glint_photo glint_lights glint_model glint_render glint_util)

