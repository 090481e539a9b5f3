# libFuzzer targets (configure with -DSPH_FUZZ=ON and CXX=clang++; see jobs/fuzz.sh).
add_executable(fuzz_scene fuzz_scene.cpp)
target_link_libraries(fuzz_scene PRIVATE sph_core)
add_executable(fuzz_checkpoint fuzz_checkpoint.cpp)
target_link_libraries(fuzz_checkpoint PRIVATE sph_io)
foreach(t fuzz_scene fuzz_checkpoint)
  target_link_options(${t} PRIVATE -fsanitize=fuzzer,address)
endforeach()
