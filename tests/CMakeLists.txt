find_package(GTest REQUIRED)
include(GoogleTest)

# Unit tests: math, neighbours, config, I/O (serial, fast).
add_executable(sph_unit_tests
  unit/test_morton.cpp
  unit/test_kernels.cpp
  unit/test_collision.cpp
  unit/test_neighbours.cpp
  unit/test_halo_select.cpp
  unit/test_config.cpp
  unit/test_hdf5.cpp
  unit/test_checkpoint.cpp
  unit/test_emitters.cpp
  render/test_surface.cpp
  unit/test_probes.cpp
  unit/test_density_diffusion.cpp
  unit/test_shifting.cpp
  unit/test_block_overflow.cpp
  unit/test_validate_checks.cpp ${CMAKE_SOURCE_DIR}/src/app/validate_checks.cpp
  unit/test_reliability.cpp ${CMAKE_SOURCE_DIR}/src/app/run_messages.cpp
  ${CMAKE_SOURCE_DIR}/src/app/run_control.cpp
  unit/test_estimate.cpp ${CMAKE_SOURCE_DIR}/src/app/estimate.cpp)
target_link_libraries(sph_unit_tests PRIVATE sph_solver GTest::gtest_main sph_warnings)
target_include_directories(sph_unit_tests PRIVATE ${HDF5_INCLUDE_DIRS})
target_link_libraries(sph_unit_tests PRIVATE ${HDF5_C_LIBRARIES})
target_compile_definitions(sph_unit_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sph_unit_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS unit)

# Validation: physics against analytic results (hydrostatic tank, dam break stability).
add_executable(sph_validation_tests validation/test_hydrostatic.cpp validation/test_dam_break.cpp
  validation/test_free_fall.cpp
  validation/test_restart.cpp
  validation/test_pcisph.cpp
  validation/test_martin_moyce.cpp
  validation/test_density_diffusion.cpp
  validation/test_water_jet.cpp
  validation/test_wall_density.cpp
  validation/test_shifting.cpp)
target_link_libraries(sph_validation_tests PRIVATE sph_solver GTest::gtest_main sph_warnings)
target_compile_definitions(sph_validation_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
# One OpenMP thread per test: CTest runs two at once (-j 2), and two 2-thread runs on 2 cores
# spin against each other at every parallel loop's barrier.
gtest_discover_tests(sph_validation_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS validation
  ENVIRONMENT OMP_NUM_THREADS=1)

# GPU tests: skip without a GPU, fail when SPH_REQUIRE_GPU=1 and none is found.
add_executable(sph_gpu_tests gpu/test_gpu_backend.cpp gpu/test_gpu_pcisph.cpp
  gpu/test_gpu_reliability.cpp gpu/test_gpu_jet.cpp gpu/test_gpu_probes.cpp
  gpu/test_gpu_pruning.cpp)
target_link_libraries(sph_gpu_tests PRIVATE sph_solver GTest::gtest_main sph_warnings)
target_compile_definitions(sph_gpu_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
gtest_discover_tests(sph_gpu_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS gpu)

# Command-line tests: the sph executable on good and bad input (exit codes and messages).
set(SPH_EXE $<TARGET_FILE:sph>)
# sph_script_test(NAME SCRIPT [ENV...]): bash tests/SCRIPT with the executable, the source tree
# and the given variables in its environment.
function(sph_script_test name script)
  add_test(NAME ${name}
    COMMAND ${CMAKE_COMMAND} -E env SPH_EXE=${SPH_EXE} SPH_SOURCE_DIR=${CMAKE_SOURCE_DIR} ${ARGN}
            bash ${CMAKE_CURRENT_SOURCE_DIR}/${script})
endfunction()
sph_script_test(cli.scene_errors cli/scene_errors.sh)
sph_script_test(cli.dam_break_xdmf cli/dam_break_xdmf.sh)
sph_script_test(cli.restart cli/restart.sh)
sph_script_test(cli.kill_checkpoint cli/kill_checkpoint.sh)
sph_script_test(cli.hard_cases cli/hard_cases.sh)
# sph validate over the tiny CI suite (one OpenMP thread per run: CTest runs two tests at once).
sph_script_test(cli.validate cli/validate.sh OMP_NUM_THREADS=1)
set_tests_properties(cli.scene_errors cli.dam_break_xdmf cli.restart cli.kill_checkpoint
  cli.hard_cases cli.validate PROPERTIES LABELS cli)
# ParaView's three XDMF readers open series.xdmf whole (both blocks, every step, the arrays);
# skipped where pvpython / xvfb-run are not installed (ParaView is optional).
sph_script_test(paraview.readers paraview/readers.sh)
set_tests_properties(paraview.readers PROPERTIES LABELS "cli;paraview" SKIP_RETURN_CODE 77
  TIMEOUT 300)
if(SPH_HAVE_EGL)
  sph_script_test(cli.render cli/render.sh)
  set_tests_properties(cli.render PROPERTIES LABELS "cli;render")
endif()

# Issue 17 (reliability, round two): one case per finding, at the command line; includes a
# two-rank case (one error message under mpirun).
sph_script_test(cli.reliability cli/reliability.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(cli.reliability PROPERTIES PROCESSORS 2 LABELS "cli;reliability;mpi"
  TIMEOUT 300 ENVIRONMENT "OMP_NUM_THREADS=1;OMPI_ALLOW_RUN_AS_ROOT=1;OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1;OMPI_MCA_rmaps_base_oversubscribe=1")

# MPI tests: their own main (rank 0 prints; other ranks print failures), one CTest entry per
# rank count. Open MPI refuses root without the ALLOW_RUN_AS_ROOT pair, and 3-4 ranks on 2 cores
# need oversubscription; set here so that a plain `ctest` works too.
set(SPH_MPI_TEST_ENV OMP_NUM_THREADS=1 OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1
    OMPI_MCA_rmaps_base_oversubscribe=1)
add_executable(sph_mpi_tests mpi/mpi_main.cpp mpi/test_dist.cpp)
target_link_libraries(sph_mpi_tests PRIVATE sph_solver GTest::gtest sph_warnings)
target_compile_definitions(sph_mpi_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
add_executable(sph_mpi_abort_helper mpi/abort_helper.cpp)
target_link_libraries(sph_mpi_abort_helper PRIVATE sph_solver sph_warnings)
foreach(np 1 2 3 4)
  add_test(NAME mpi.dist_np${np}
    COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
            $<TARGET_FILE:sph_mpi_tests> ${MPIEXEC_POSTFLAGS})
  set_tests_properties(mpi.dist_np${np} PROPERTIES PROCESSORS ${np} LABELS mpi TIMEOUT 300
    ENVIRONMENT "${SPH_MPI_TEST_ENV}")
endforeach()
# One rank throws while the other waits in a collective: the job must end non-zero, quickly,
# with that rank's message (timeout 60 turns a hang into exit code 124).
add_test(NAME mpi.failing_rank_aborts
  COMMAND bash -c "out=$(timeout 60 ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} 2 ${MPIEXEC_PREFLAGS} $<TARGET_FILE:sph_mpi_abort_helper> ${MPIEXEC_POSTFLAGS} 2>&1); rc=$?; echo \"$out\"; test $rc -ne 0 -a $rc -ne 124 && echo \"$out\" | grep -q 'rank 1 of 2: deliberate failure'")
set_tests_properties(mpi.failing_rank_aborts PROPERTIES PROCESSORS 2 LABELS mpi TIMEOUT 90
  ENVIRONMENT "${SPH_MPI_TEST_ENV}")

# [catalyst] on bad input in every build (missing script, interval <= 0, no Catalyst built in),
# and with Catalyst a script that does not load or raises, at 1 and 2 ranks.
sph_script_test(cli.catalyst_errors cli/catalyst_errors.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(cli.catalyst_errors PROPERTIES LABELS "cli;mpi;catalyst" PROCESSORS 2
  TIMEOUT 300 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
# ParaView Catalyst in situ at 1 and 2 ranks under xvfb-run: the shipped pipelines' PNGs and
# extracts (paraview/catalyst.sh); skipped in builds without Catalyst or without pvpython.
foreach(np 1 2)
  sph_script_test(paraview.catalyst_np${np} paraview/catalyst.sh NP=${np}
    MPIEXEC=${MPIEXEC_EXECUTABLE})
  set_tests_properties(paraview.catalyst_np${np} PROPERTIES LABELS "cli;paraview;mpi;catalyst"
    PROCESSORS ${np} SKIP_RETURN_CODE 77 TIMEOUT 300 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
endforeach()

# probes.csv of sph run: header and rows, restart continuation, 2 and 3 ranks equal to one.
sph_script_test(cli.probes cli/probes.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(cli.probes PROPERTIES PROCESSORS 2 LABELS "cli;mpi" TIMEOUT 300
  ENVIRONMENT "${SPH_MPI_TEST_ENV}")

# Open scenes (issue 16): emitted/removed counts, restart mid-fill bitwise at 1-3 ranks, the
# collective step files with gaps in the ids, the outflow splash with and without removal.
sph_script_test(cli.water_jet cli/water_jet.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(cli.water_jet PROPERTIES PROCESSORS 2 LABELS "cli;mpi" TIMEOUT 600
  ENVIRONMENT "${SPH_MPI_TEST_ENV}")

# Output at several ranks equals the one-rank output (collective parallel-HDF5 writes).
foreach(np 2 4)
  sph_script_test(mpi.output_np${np} mpi/collective_output.sh NP=${np} MPIEXEC=${MPIEXEC_EXECUTABLE})
  set_tests_properties(mpi.output_np${np} PROPERTIES PROCESSORS ${np} LABELS mpi TIMEOUT 300
    ENVIRONMENT "${SPH_MPI_TEST_ENV}")
endforeach()

# Rendering (EGL on Mesa in CI): distance field against brute force, images against stored
# references (tests/render/reference; SPH_UPDATE_REFERENCES=1 rewrites them).
if(SPH_HAVE_EGL)
  add_executable(sph_render_tests render/test_distance_field.cpp render/test_images.cpp)
  target_link_libraries(sph_render_tests PRIVATE sph_render sph_solver GTest::gtest_main sph_warnings)
  target_compile_definitions(sph_render_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  gtest_discover_tests(sph_render_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS render)
  # How far two frames differ (mean / max RGB, where): tests/mpi/render_scalable.sh.
  add_executable(sph_image_diff render/image_diff.cpp)
  target_link_libraries(sph_image_diff PRIVATE sph_render sph_warnings)
  if(SPH_HAVE_CUDA)
    add_executable(sph_gpu_render_tests gpu/test_gpu_render.cpp)
    target_link_libraries(sph_gpu_render_tests PRIVATE sph_render sph_solver GTest::gtest_main sph_warnings)
    target_compile_definitions(sph_gpu_render_tests PRIVATE SPH_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
    gtest_discover_tests(sph_gpu_render_tests DISCOVERY_TIMEOUT 60 PROPERTIES LABELS "gpu;render")
  endif()
endif()

# Frames of runs on 2 and 3 ranks (exact compositing) bitwise equal to the one-rank frames, on
# the CPU (Mesa) path; the CUDA variant skips without a GPU (SPH_REQUIRE_GPU=1 makes it fail).
if(SPH_HAVE_EGL)
  sph_script_test(mpi.render_composite mpi/render_composite.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
  sph_script_test(gpu.render_composite mpi/render_composite.sh MPIEXEC=${MPIEXEC_EXECUTABLE}
    BACKEND=cuda)
  set_tests_properties(mpi.render_composite PROPERTIES PROCESSORS 2 LABELS "mpi;render"
    TIMEOUT 300 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
  set_tests_properties(gpu.render_composite PROPERTIES PROCESSORS 2 LABELS "gpu;render;mpi"
    TIMEOUT 300 SKIP_RETURN_CODE 77 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
  # Scalable compositing: frames at 2-4 ranks within 1/255 (mean |RGB diff|) of the one-rank
  # exact frame with refraction off, binary swap = direct send, bad combinations exit 2.
  set(SPH_IMAGE_DIFF SPH_IMAGE_DIFF=$<TARGET_FILE:sph_image_diff>)
  sph_script_test(mpi.render_scalable mpi/render_scalable.sh MPIEXEC=${MPIEXEC_EXECUTABLE}
    ${SPH_IMAGE_DIFF})
  sph_script_test(gpu.render_scalable mpi/render_scalable.sh MPIEXEC=${MPIEXEC_EXECUTABLE}
    ${SPH_IMAGE_DIFF} BACKEND=cuda)
  set_tests_properties(mpi.render_scalable PROPERTIES PROCESSORS 2 LABELS "mpi;render"
    TIMEOUT 600 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
  set_tests_properties(gpu.render_scalable PROPERTIES PROCESSORS 2 LABELS "gpu;render;mpi"
    TIMEOUT 600 SKIP_RETURN_CODE 77 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
  # The depth compositing algorithms against a serial reference at 1-4 ranks.
  add_executable(sph_mpi_composite_tests mpi/mpi_main.cpp mpi/test_depth_composite.cpp)
  target_link_libraries(sph_mpi_composite_tests PRIVATE sph_render GTest::gtest sph_warnings)
  foreach(np 1 2 3 4)
    add_test(NAME mpi.depth_composite_np${np}
      COMMAND ${MPIEXEC_EXECUTABLE} ${MPIEXEC_NUMPROC_FLAG} ${np} ${MPIEXEC_PREFLAGS}
              $<TARGET_FILE:sph_mpi_composite_tests> ${MPIEXEC_POSTFLAGS})
    set_tests_properties(mpi.depth_composite_np${np} PROPERTIES PROCESSORS ${np}
      LABELS "mpi;render" TIMEOUT 120 ENVIRONMENT "${SPH_MPI_TEST_ENV}")
  endforeach()
endif()

# Checkpoint/restart under MPI: bitwise continuation at 1 and 2 ranks and across rank counts,
# signals and the wall limit stopping every rank together. Killing one rank ends the job.
# sph estimate against real runs at 1 and 2 ranks (particle counts, peak RSS).
sph_script_test(cli.estimate cli/estimate.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(cli.estimate PROPERTIES PROCESSORS 2 LABELS "cli;mpi" TIMEOUT 300
  ENVIRONMENT "${SPH_MPI_TEST_ENV}")
sph_script_test(mpi.restart_np2 mpi/restart_dist.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
sph_script_test(mpi.kill_rank_np2 mpi/kill_rank.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(mpi.restart_np2 mpi.kill_rank_np2 PROPERTIES PROCESSORS 2 LABELS mpi
  TIMEOUT 300 ENVIRONMENT "${SPH_MPI_TEST_ENV}")

# The Slurm job scripts (jobs/slurm/) on a real one-node Slurm that the test starts and stops
# (Debian's slurmctld, slurmd, munge; jobs/setup.sh installs them); needs root.
sph_script_test(slurm.jobs slurm/slurm_jobs.sh MPIEXEC=${MPIEXEC_EXECUTABLE})
set_tests_properties(slurm.jobs PROPERTIES PROCESSORS 2 LABELS "slurm;mpi" TIMEOUT 900
  RESOURCE_LOCK slurm ENVIRONMENT "${SPH_MPI_TEST_ENV}")
