find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: math, neighbours, config, I/O (serial, fast).
add_executable(sph_unit_tests
  unit/test_morton.cpp
  unit/test_kernels.cpp
  unit/test_collision.cpp
  unit/test_neighbours.cpp
  unit/test_config.cpp
  unit/test_hdf5.cpp)
target_link_libraries(sph_unit_tests PRIVATE sph_solver GTest::gtest_main sph_warnings)
target_include_directories(sph_unit_tests PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(sph_unit_tests PRIVATE ${HDF5_C_LIBRARIES})
target_compile_definitions(sph_unit_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sph_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Validation: physics against analytic results (hydrostatic tank, dam break stability).
add_executable(sph_validation_tests validation/test_hydrostatic.cpp validation/test_dam_break.cpp)
target_link_libraries(sph_validation_tests PRIVATE sph_solver GTest::gtest_main sph_warnings)
target_compile_definitions(sph_validation_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sph_validation_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS validation)

# GPU tests: skip without a GPU, fail when SPH_REQUIRE_GPU=1 and none is found.
add_executable(sph_gpu_tests gpu/test_gpu_backend.cpp)
target_link_libraries(sph_gpu_tests PRIVATE sph_solver GTest::gtest_main sph_warnings)
target_compile_definitions(sph_gpu_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sph_gpu_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gpu)

# Command-line tests: the sph executable on good and bad input (exit codes and messages).
set(SPH_EXE $<TARGET_FILE:sph>)
set(CLI_DIR ${CMAKE_CURRENT_SOURCE_DIR}/cli)
add_test(NAME cli.scene_errors
  COMMAND ${CMAKE_COMMAND} -E env SPH_EXE=${SPH_EXE} SPH_SOURCE_DIR=${CMAKE_SOURCE_DIR}
          bash ${CLI_DIR}/scene_errors.sh)
add_test(NAME cli.dam_break_xdmf
  COMMAND ${CMAKE_COMMAND} -E env SPH_EXE=${SPH_EXE} SPH_SOURCE_DIR=${CMAKE_SOURCE_DIR}
          bash ${CLI_DIR}/dam_break_xdmf.sh)
set_tests_properties(cli.scene_errors cli.dam_break_xdmf PROPERTIES LABELS cli)
