# libFuzzer targets (clang, -DMARRT_FUZZ=ON) for everything a remote caller controls: the open
# message, frames, meshes, calibration YAML, and the server's configuration. deploy/fuzz.sh builds
# only these and runs each for a bounded time on the seed corpora in corpus/.
foreach(target open frame mesh calibration config)
  add_executable(fuzz_${target} fuzz_${target}.cc)
  target_include_directories(fuzz_${target} PRIVATE ${PROJECT_SOURCE_DIR})
  target_link_options(fuzz_${target} PRIVATE -fsanitize=fuzzer)
  set_target_properties(fuzz_${target} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/fuzz)
endforeach()
target_link_libraries(fuzz_open PRIVATE marrt_service)
target_link_libraries(fuzz_frame PRIVATE marrt_service)
target_link_libraries(fuzz_mesh PRIVATE marrt_core_render)
target_link_libraries(fuzz_calibration PRIVATE marrt_core_camera)
target_link_libraries(fuzz_config PRIVATE marrt_service)
