# Turns the GLSL files under shaders/ into a C++ header of raw string literals, so the sph binary
# carries its shaders and does not depend on the source tree. Run as a CMake script:
#   cmake -DOUT=<header> -DSHADERS="a.glsl|b.glsl" -P embed_shaders.cmake
string(REPLACE "|" ";" SHADERS "${SHADERS}")
set(text "// Generated from shaders/*.glsl by cmake/embed_shaders.cmake; do not edit.\n#pragma once\n\n")
string(APPEND text "namespace sph::shaders {\n\n")
foreach(f ${SHADERS})
  get_filename_component(name "${f}" NAME_WE)
  get_filename_component(ext "${f}" EXT)
  string(REPLACE "." "_" ext "${ext}")
  file(READ "${f}" body)
  string(APPEND text "inline constexpr const char* k_${name}${ext} = R\"sph_glsl(${body})sph_glsl\";\n\n")
endforeach()
string(APPEND text "}  // namespace sph::shaders\n")
# Write only when changed, so dependent objects are not rebuilt for nothing.
if(EXISTS "${OUT}")
  file(READ "${OUT}" old)
  if(old STREQUAL text)
    return()
  endif()
endif()
file(WRITE "${OUT}" "${text}")
