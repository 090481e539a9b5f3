cmake_minimum_required(VERSION 3.25)
project(sph VERSION 0.1.0 LANGUAGES C CXX)

# ---- options -------------------------------------------------------------------------------
set(SPH_ENABLE_CUDA AUTO CACHE STRING "CUDA backend: ON, OFF or AUTO (on when nvcc is found)")
set(SPH_ENABLE_EGL AUTO CACHE STRING "Headless EGL renderer: ON, OFF or AUTO")
set(SPH_ENABLE_CATALYST AUTO CACHE STRING "ParaView Catalyst adaptor: ON, OFF or AUTO")
set_property(CACHE SPH_ENABLE_CUDA PROPERTY STRINGS AUTO ON OFF)
set_property(CACHE SPH_ENABLE_EGL PROPERTY STRINGS AUTO ON OFF)
set_property(CACHE SPH_ENABLE_CATALYST PROPERTY STRINGS AUTO ON OFF)
option(SPH_WARNINGS_AS_ERRORS "Treat compiler warnings as errors" OFF)
option(SPH_BUILD_TESTS "Build the tests" ON)
option(SPH_FUZZ "Build the libFuzzer targets in tests/fuzz (clang; instruments everything with ASan)" OFF)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

if(SPH_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SPH_FUZZ=ON needs clang (CXX=clang++ CC=clang); found ${CMAKE_CXX_COMPILER_ID}")
  endif()
  add_compile_options(-fsanitize=fuzzer-no-link,address -fno-omit-frame-pointer -g)
  add_link_options(-fsanitize=address)
endif()

# ---- required dependencies -------------------------------------------------------------------
set(MPI_CXX_SKIP_MPICXX ON)
find_package(MPI REQUIRED COMPONENTS C CXX)
set(HDF5_PREFER_PARALLEL ON)
find_package(HDF5 REQUIRED COMPONENTS C)
find_package(OpenMP REQUIRED COMPONENTS CXX)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_path(TOMLPP_INCLUDE_DIR toml++/toml.h REQUIRED)

# ---- optional: CUDA --------------------------------------------------------------------------
set(SPH_HAVE_CUDA OFF)
if(NOT SPH_ENABLE_CUDA STREQUAL "OFF")
  include(CheckLanguage)
  check_language(CUDA)
  if(CMAKE_CUDA_COMPILER)
    if(NOT DEFINED CMAKE_CUDA_ARCHITECTURES)
      set(CMAKE_CUDA_ARCHITECTURES 90)
    endif()
    enable_language(CUDA)
    find_package(CUDAToolkit REQUIRED)
    set(CMAKE_CUDA_STANDARD 17)
    set(CMAKE_CUDA_STANDARD_REQUIRED ON)
    set(SPH_HAVE_CUDA ON)
  elseif(SPH_ENABLE_CUDA STREQUAL "ON")
    message(FATAL_ERROR "SPH_ENABLE_CUDA=ON but no CUDA compiler was found")
  endif()
endif()

# ---- optional: EGL / OpenGL ------------------------------------------------------------------
set(SPH_HAVE_EGL OFF)
if(NOT SPH_ENABLE_EGL STREQUAL "OFF")
  set(OpenGL_GL_PREFERENCE GLVND)
  find_package(OpenGL COMPONENTS OpenGL EGL)
  find_package(PNG)
  if(OpenGL_OpenGL_FOUND AND OpenGL_EGL_FOUND AND PNG_FOUND)
    set(SPH_HAVE_EGL ON)
  elseif(SPH_ENABLE_EGL STREQUAL "ON")
    message(FATAL_ERROR "SPH_ENABLE_EGL=ON but EGL/OpenGL/libpng were not all found "
                        "(OpenGL ${OpenGL_OpenGL_FOUND}, EGL ${OpenGL_EGL_FOUND}, PNG ${PNG_FOUND})")
  endif()
endif()

# ---- optional: ParaView Catalyst -------------------------------------------------------------
include(${CMAKE_SOURCE_DIR}/cmake/catalyst.cmake)

# ---- warnings ----------------------------------------------------------------------------------
add_library(sph_warnings INTERFACE)
target_compile_options(sph_warnings INTERFACE
  $<$<COMPILE_LANGUAGE:CXX>:-Wall -Wextra -Wpedantic -Wno-unused-parameter>
  $<$<COMPILE_LANGUAGE:CUDA>:-Xcudafe=--display_error_number --Werror=cross-execution-space-call>)
if(SPH_WARNINGS_AS_ERRORS)
  target_compile_options(sph_warnings INTERFACE $<$<COMPILE_LANGUAGE:CXX>:-Werror>)
endif()

# Version and git hash for run metadata: written at configure time and refreshed on every build
# (cmake/build_info.cmake), so that outputs name the commit the binary was built from.
set(SPH_BUILD_INFO_ARGS -DSRC=${CMAKE_SOURCE_DIR} -DOUT=${CMAKE_BINARY_DIR}/generated/core/build_info.h
  -DIN=${CMAKE_SOURCE_DIR}/src/core/build_info.h.in -DVERSION=${PROJECT_VERSION})
execute_process(COMMAND ${CMAKE_COMMAND} ${SPH_BUILD_INFO_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/build_info.cmake)
file(STRINGS ${CMAKE_BINARY_DIR}/generated/core/build_info.h SPH_GIT_HASH REGEX "SPH_GIT_HASH")
string(REGEX REPLACE ".*\"(.*)\".*" "\\1" SPH_GIT_HASH "${SPH_GIT_HASH}")
add_custom_target(sph_build_info
  COMMAND ${CMAKE_COMMAND} ${SPH_BUILD_INFO_ARGS} -P ${CMAKE_SOURCE_DIR}/cmake/build_info.cmake
  BYPRODUCTS ${CMAKE_BINARY_DIR}/generated/core/build_info.h
  COMMENT "git hash for build_info.h")

# ---- layers ------------------------------------------------------------------------------------
# kernels: header-only host-device math (kernels/*.cuh)
add_library(sph_kernels INTERFACE)
target_include_directories(sph_kernels INTERFACE ${CMAKE_SOURCE_DIR}/kernels)

# core: config schema, scene building, logging, errors
add_library(sph_core STATIC
  src/core/config.cpp
  src/core/config_checks.cpp
  src/core/schema.cpp
  src/core/scene.cpp
  src/core/emitters.cpp
  src/core/particle_store.cpp
  src/core/log.cpp
  src/core/run_checks.cpp
  src/core/wall_sensor.cpp)
target_include_directories(sph_core PUBLIC ${CMAKE_SOURCE_DIR}/src ${CMAKE_BINARY_DIR}/generated)
target_include_directories(sph_core PRIVATE ${TOMLPP_INCLUDE_DIR})
target_link_libraries(sph_core PUBLIC sph_kernels fmt::fmt MPI::MPI_CXX PRIVATE sph_warnings)

# io: HDF5 + XDMF time series
add_library(sph_io STATIC src/io/hdf5_writer.cpp src/io/h5_util.cpp src/io/checkpoint.cpp src/io/xdmf.cpp src/io/io_info.cpp
  src/io/output_files.cpp)
target_link_libraries(sph_io PUBLIC sph_core PRIVATE sph_warnings)
target_include_directories(sph_io PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(sph_io PRIVATE ${HDF5_C_LIBRARIES})
target_compile_definitions(sph_io PRIVATE ${HDF5_DEFINITIONS})
if(HDF5_IS_PARALLEL)
  target_compile_definitions(sph_io PRIVATE SPH_HDF5_PARALLEL=1)
endif()

# io: the ParaView Catalyst adaptor (src/io/catalyst_adaptor.h), in every build; with Catalyst
# also its plugin libsph_catalyst.so beside sph, the only target that sees VTK/ParaView headers
# (imported targets' include folders are SYSTEM, so -Werror does not apply to them). sph loads
# the plugin with dlopen only for scenes with [catalyst] (catalyst_plugin.h says why).
add_library(sph_catalyst STATIC src/io/catalyst_adaptor.cpp)
target_link_libraries(sph_catalyst PUBLIC sph_core PRIVATE ${CMAKE_DL_LIBS} sph_warnings)
if(SPH_HAVE_CATALYST)
  add_library(sph_catalyst_plugin MODULE src/io/catalyst_vtk.cpp)
  set_target_properties(sph_catalyst_plugin PROPERTIES OUTPUT_NAME sph_catalyst PREFIX lib
    LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR} CXX_VISIBILITY_PRESET hidden
    VISIBILITY_INLINES_HIDDEN ON)
  target_include_directories(sph_catalyst_plugin PRIVATE ${CMAKE_SOURCE_DIR}/src)
  # libpython itself: ParaView's Python libraries leave it to the executable (pvpython links
  # it), and sph does not.
  if(NOT TARGET Python3::Python)
    find_package(Python3 REQUIRED COMPONENTS Development.Embed)
  endif()
  target_link_libraries(sph_catalyst_plugin PRIVATE ParaView::Catalyst ParaView::PythonCatalyst
    VTK::CommonDataModel VTK::ParallelMPI VTK::PythonInterpreter Python3::Python MPI::MPI_CXX
    sph_warnings)
  vtk_module_autoinit(TARGETS sph_catalyst_plugin MODULES ParaView::Catalyst
    ParaView::PythonCatalyst VTK::CommonDataModel VTK::ParallelMPI)
  target_compile_definitions(sph_catalyst_plugin PRIVATE SPH_PARAVIEW_VERSION="${ParaView_VERSION}")
  target_compile_definitions(sph_catalyst PRIVATE SPH_HAVE_CATALYST=1
    SPH_CATALYST_PLUGIN_PATH="$<TARGET_FILE:sph_catalyst_plugin>")
  add_dependencies(sph_catalyst sph_catalyst_plugin)
endif()

# backends: the CPU reference (OpenMP) and the CUDA backend
add_library(sph_backend STATIC
  src/backend/cpu/cpu_backend.cpp
  src/backend/cpu/cpu_neighbours.cpp
  src/backend/probe_query.cpp)
target_link_libraries(sph_backend PUBLIC sph_core OpenMP::OpenMP_CXX PRIVATE sph_warnings)

if(SPH_HAVE_CUDA)
  add_library(sph_backend_cuda STATIC
    kernels/sort_keys.cu
    kernels/blocks.cu
    kernels/density.cu
    kernels/forces.cu
    kernels/pcisph.cu
    kernels/surface.cu
    kernels/distribution.cu
    kernels/probes.cu
    src/backend/cuda/cuda_backend.cpp
    src/backend/cuda/cuda_distribution.cpp
    src/backend/cuda/cuda_probes.cpp
    src/backend/cuda/cuda_device.cpp)
  set_target_properties(sph_backend_cuda PROPERTIES CUDA_SEPARABLE_COMPILATION OFF)
  # Probe samples must equal the host reference bit for bit (kernels/probes.cuh): no FMA.
  set_source_files_properties(kernels/probes.cu PROPERTIES COMPILE_OPTIONS "-fmad=false")
  target_compile_options(sph_backend_cuda PRIVATE
    $<$<COMPILE_LANGUAGE:CUDA>:--expt-relaxed-constexpr -lineinfo>)
  target_link_libraries(sph_backend_cuda PUBLIC sph_core CUDA::cudart PRIVATE sph_warnings)
  target_link_libraries(sph_backend PUBLIC sph_backend_cuda)
  target_compile_definitions(sph_backend PUBLIC SPH_HAVE_CUDA=1)
else()
  target_sources(sph_backend PRIVATE src/backend/cuda/no_cuda.cpp)
endif()

# dist: MPI decomposition by Z-order key ranges, migration and halo plans
add_library(sph_dist STATIC src/dist/comm_plan.cpp src/dist/decomposition.cpp src/dist/domain.cpp)
target_link_libraries(sph_dist PUBLIC sph_backend PRIVATE sph_warnings)

# solver: time stepping, WCSPH, guards, the distributed (MPI) driver
add_library(sph_solver STATIC src/solver/solver.cpp src/solver/guards.cpp src/solver/probes.cpp
  src/solver/emission.cpp
  src/solver/diagnostics.cpp)
target_link_libraries(sph_solver PUBLIC sph_backend sph_io sph_dist PRIVATE sph_warnings)

# render: headless EGL + OpenGL 4.5 raycaster of the partial distance field (paper section 4).
# The GLSL sources under shaders/ are embedded into a generated header at build time.
if(SPH_HAVE_EGL)
  file(GLOB SPH_SHADERS CONFIGURE_DEPENDS ${CMAKE_SOURCE_DIR}/shaders/*.glsl)
  set(SPH_SHADER_HEADER ${CMAKE_BINARY_DIR}/generated/render/shaders_embedded.h)
  string(REPLACE ";" "|" SPH_SHADER_LIST "${SPH_SHADERS}")
  add_custom_command(OUTPUT ${SPH_SHADER_HEADER}
    COMMAND ${CMAKE_COMMAND} -DOUT=${SPH_SHADER_HEADER} -DSHADERS=${SPH_SHADER_LIST}
            -P ${CMAKE_SOURCE_DIR}/cmake/embed_shaders.cmake
    DEPENDS ${SPH_SHADERS} ${CMAKE_SOURCE_DIR}/cmake/embed_shaders.cmake
    COMMENT "Embedding shaders/*.glsl" VERBATIM)
  add_library(sph_render STATIC src/render/egl_context.cpp src/render/gl_util.cpp
    src/render/png_io.cpp src/render/distance_field.cpp src/render/raycaster.cpp
    src/render/frame_renderer.cpp src/render/render_settings.cpp src/render/compositor.cpp
    src/render/depth_composite.cpp src/render/scalable_compositor.cpp
    ${SPH_SHADER_HEADER})
  target_link_libraries(sph_render PUBLIC sph_backend OpenGL::OpenGL OpenGL::EGL PNG::PNG
    MPI::MPI_CXX PRIVATE sph_warnings)
  target_compile_definitions(sph_render PUBLIC SPH_HAVE_EGL=1)
  if(SPH_HAVE_CUDA)
    # The field on the GPU, written into the OpenGL 3D texture through CUDA-OpenGL interop.
    add_library(sph_render_cuda STATIC kernels/distance_field.cu src/render/gpu_field.cpp)
    set_source_files_properties(kernels/distance_field.cu PROPERTIES COMPILE_OPTIONS "-fmad=false")
    target_link_libraries(sph_render_cuda PUBLIC sph_backend_cuda OpenGL::OpenGL PRIVATE sph_warnings)
    target_link_libraries(sph_render PUBLIC sph_render_cuda)
    target_compile_definitions(sph_render PUBLIC SPH_RENDER_CUDA=1)
  endif()
endif()

# the sph executable
add_executable(sph src/app/main.cpp src/app/cmd_run.cpp src/app/cmd_info.cpp src/app/cmd_bench.cpp
  src/app/run_setup.cpp src/app/run_loop.cpp src/app/run_control.cpp src/app/cmd_render.cpp
  src/app/frames.cpp src/app/cmd_validate.cpp src/app/validate_checks.cpp src/app/validate_plots.cpp
  src/app/run_messages.cpp src/app/cmd_estimate.cpp src/app/estimate.cpp)
target_link_libraries(sph PRIVATE sph_solver sph_catalyst CLI11::CLI11 sph_warnings)
add_dependencies(sph sph_build_info)
target_include_directories(sph PRIVATE ${TOMLPP_INCLUDE_DIR})  # sph validate reads suite files
if(SPH_HAVE_EGL)
  target_link_libraries(sph PRIVATE sph_render)
endif()
target_compile_definitions(sph PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")

# ---- tests -------------------------------------------------------------------------------------
if(SPH_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()

if(SPH_FUZZ)
  add_subdirectory(tests/fuzz)
endif()

# ---- feature summary ---------------------------------------------------------------------------
message(STATUS "")
message(STATUS "sph ${PROJECT_VERSION} (git ${SPH_GIT_HASH}) configuration:")
message(STATUS "  build type        : ${CMAKE_BUILD_TYPE}")
message(STATUS "  MPI               : ${MPI_CXX_VERSION} (${MPIEXEC_EXECUTABLE})")
message(STATUS "  HDF5              : ${HDF5_VERSION} (parallel: ${HDF5_IS_PARALLEL})")
message(STATUS "  OpenMP            : ${OpenMP_CXX_VERSION}")
message(STATUS "  CUDA backend      : ${SPH_HAVE_CUDA} (SPH_ENABLE_CUDA=${SPH_ENABLE_CUDA}, arch ${CMAKE_CUDA_ARCHITECTURES})")
message(STATUS "  EGL renderer      : ${SPH_HAVE_EGL} (SPH_ENABLE_EGL=${SPH_ENABLE_EGL})")
message(STATUS "  Catalyst          : ${SPH_HAVE_CATALYST} (SPH_ENABLE_CATALYST=${SPH_ENABLE_CATALYST}${SPH_CATALYST_NOTE})")
message(STATUS "  tests             : ${SPH_BUILD_TESTS}")
message(STATUS "")
