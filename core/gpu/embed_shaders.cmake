# Writes OUT: a C++ file defining one `const char* const` per shader file, named
# kShader_<file name with dots as underscores>, holding the file's text.
string(REPLACE "|" ";" SHADERS "${SHADERS}")
set(content "// Generated from core/gpu/shaders by embed_shaders.cmake: do not edit.\nnamespace glint::gpu::shaders {\n")
foreach(f ${SHADERS})
  get_filename_component(name ${f} NAME)
  string(REPLACE "." "_" sym ${name})
  file(READ ${f} text)
  string(APPEND content "extern const char* const kShader_${sym};\nconst char* const kShader_${sym} = R\"glsl(${text})glsl\";\n")
endforeach()
string(APPEND content "}  // namespace glint::gpu::shaders\n")
file(WRITE ${OUT}.tmp "${content}")
execute_process(COMMAND ${CMAKE_COMMAND} -E copy_if_different ${OUT}.tmp ${OUT})
