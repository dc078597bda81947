# core: geometry, calibration, fitting, coverage, simulation.
# No HTTP, JSON, camera-driver or GL headers here (GL lives under core/gpu only).
glint_add_library(glint_util
  SRCS util/parallel.cc util/data_dir.cc util/glb.cc
  PUBLIC_DEPS Threads::Threads)
target_compile_definitions(glint_util PRIVATE GLINT_DEFAULT_DATA_DIR="${GLINT_SHARED_DATA_DIR}")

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

# core/hdr: clipping of the fit's samples, bracket plans, the merge of a bracket.
glint_add_library(glint_hdr
  SRCS hdr/hdr.cc
  PUBLIC_DEPS glint_photo glint_util ${OpenCV_LIBS})

glint_add_library(glint_lights
  SRCS lights/lights.cc lights/lp_file.cc lights/dome.cc
  PUBLIC_DEPS Eigen3::Eigen glint_camera glint_util)

glint_add_library(glint_model
  SRCS model/phong.cc
  PUBLIC_DEPS Eigen3::Eigen)

glint_add_library(glint_render
  SRCS render/raster.cc render/shadow_map.cc render/renderer.cc
  PUBLIC_DEPS glint_mesh glint_camera glint_lights glint_model glint_photo glint_util)

glint_add_library(glint_fit
  SRCS fit/samples.cc fit/sampler.cc fit/seed_fit.cc fit/robust_fit.cc fit/vertex_model.cc fit/shared_lobes.cc fit/fitter.cc fit/model_io.cc fit/gltf_buffers.cc
       fit/simd_fitter.cc fit/sample_store.cc fit/simd_kernel_sse2.cc fit/simd_kernel_avx2.cc fit/simd_kernel_avx512.cc
  PUBLIC_DEPS glint_mesh glint_camera glint_photo glint_lights glint_model glint_render glint_util)
# The vectorised kernel: -O3 (full vectoriser cost model), no errno/trap semantics
# (lets sqrt and selects vectorise; the kernel never reads errno). One copy for the
# x86-64 baseline and one for AVX2+FMA+F16C, picked at run time (CI is generic x86-64,
# so no -march=native).
set(GLINT_SIMD_FLAGS -O3 -fno-math-errno -fno-trapping-math)
set_source_files_properties(fit/simd_kernel_sse2.cc PROPERTIES COMPILE_OPTIONS "${GLINT_SIMD_FLAGS}")
set_source_files_properties(fit/simd_kernel_avx2.cc PROPERTIES COMPILE_OPTIONS "${GLINT_SIMD_FLAGS};-mavx2;-mfma;-mf16c")
set_source_files_properties(fit/simd_kernel_avx512.cc PROPERTIES COMPILE_OPTIONS
  "${GLINT_SIMD_FLAGS};-mavx512f;-mavx512bw;-mavx512dq;-mavx512vl;-mavx2;-mfma;-mf16c;-mprefer-vector-width=512")


glint_add_library(glint_sim
  SRCS sim/scene.cc sim/builtin_meshes.cc sim/materials.cc sim/simulator.cc sim/effects.cc sim/synthetic_samples.cc
       sim/depth_relief.cc
  PUBLIC_DEPS glint_mesh glint_camera glint_lights glint_model glint_render glint_photo glint_fit glint_util
  PRIVATE_DEPS ZLIB::ZLIB)


glint_add_library(glint_plan
  SRCS plan/coverage.cc plan/rig.cc plan/next_light.cc plan/uncertainty_planner.cc plan/seed_bins.cc
  PUBLIC_DEPS glint_fit glint_mesh glint_camera glint_render glint_util)

# core/align: the camera from clicked pairs, refined by Mutual Correspondences.
glint_add_library(glint_align
  SRCS align/correspondences.cc align/mutual_information.cc align/align_render.cc align/nelder_mead.cc
       align/refine.cc align/overlay.cc align/align.cc
  PUBLIC_DEPS glint_mesh glint_camera glint_photo glint_render glint_util ${OpenCV_LIBS})

glint_add_library(glint_eval
  SRCS eval/compare.cc eval/plan_eval.cc eval/align_eval.cc eval/mesh_holdout.cc
  PUBLIC_DEPS glint_fit glint_mesh glint_plan glint_sim glint_align glint_render glint_photo glint_lights glint_camera
  PRIVATE_DEPS glint_rti)

# core/gpu: headless OpenGL 4.5 through EGL (libepoxy). The only place GL appears.
find_package(PkgConfig REQUIRED)
pkg_check_modules(EPOXY REQUIRED IMPORTED_TARGET epoxy)
file(GLOB GLINT_SHADERS CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/gpu/shaders/*)
set(GLINT_SHADERS_CC ${CMAKE_CURRENT_BINARY_DIR}/gpu/shaders_embedded.cc)
string(REPLACE ";" "|" GLINT_SHADERS_ARG "${GLINT_SHADERS}")
add_custom_command(OUTPUT ${GLINT_SHADERS_CC}
  COMMAND ${CMAKE_COMMAND} -DOUT=${GLINT_SHADERS_CC} -DSHADERS=${GLINT_SHADERS_ARG}
          -P ${CMAKE_CURRENT_SOURCE_DIR}/gpu/embed_shaders.cmake
  DEPENDS ${GLINT_SHADERS} ${CMAKE_CURRENT_SOURCE_DIR}/gpu/embed_shaders.cmake
  COMMENT "Embedding core/gpu/shaders" VERBATIM)
glint_add_library(glint_gpu
  SRCS gpu/gl_context.cc gpu/gl_program.cc gpu/gl_fitter.cc gpu/gl_backend.cc gpu/gl_align_renderer.cc gpu/gl_sampler.cc gpu/gl_shared_solver.cc ${GLINT_SHADERS_CC}
  PUBLIC_DEPS glint_fit glint_align glint_util
  PRIVATE_DEPS PkgConfig::EPOXY)

# core/live: the capture session's fit on one worker thread, with versioned snapshots.
glint_add_library(glint_live
  SRCS live/live_fit.cc
  PUBLIC_DEPS glint_fit glint_plan glint_util)

# core/rti: objects without a scan. Image-space fits (one vertex per pixel or block),
# robust photometric stereo, the classic PTM baseline, leave-one-out evaluation and the
# viewers' formats (libjpeg: relight's planes are 4:4:4 JPEGs, which imgcodecs cannot ask for).
find_package(JPEG REQUIRED)
glint_add_library(glint_rti
  SRCS rti/rti_stack.cc rti/image_grid.cc rti/normal_maps.cc rti/photometric_stereo.cc rti/image_fit.cc
       rti/ptm.cc rti/holdout.cc rti/maps_io.cc rti/image_quality.cc rti/rti_export.cc rti/heights.cc
       rti/cast_shadows.cc rti/hybrid.cc rti/hybrid_fit.cc
  PUBLIC_DEPS glint_fit glint_photo glint_lights glint_camera glint_mesh glint_model glint_render glint_util
  PRIVATE_DEPS opencv_imgproc opencv_imgcodecs JPEG::JPEG)
# core/calib: light directions from chrome spheres, colour correction from a ColorChecker
# (OpenCV imgproc and contrib's mcc: the chart detector and the ccm reference model).
glint_add_library(glint_calib
  SRCS calib/color_space.cc calib/ciede2000.cc calib/chrome_sphere.cc calib/highlight.cc calib/light_direction.cc
       calib/light_calibration.cc calib/color_reference.cc calib/color_chart.cc calib/color_correction.cc
       calib/dome_calibration.cc
  PUBLIC_DEPS Eigen3::Eigen glint_camera glint_photo glint_lights glint_util
  PRIVATE_DEPS opencv_imgproc opencv_mcc)
