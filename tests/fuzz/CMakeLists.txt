# libFuzzer targets, one per input format (tests/fuzz/harness.h), in a clang build with
# -DSDFKIT_FUZZ=ON (make fuzz). The replay tool and its tests are part of the normal suite
# (tests/CMakeLists.txt).
foreach(t scene glb gltf obj ply stl off vdb)
  add_executable(fuzz_${t} fuzz_main.cpp harness.cpp)
  target_compile_definitions(fuzz_${t} PRIVATE SDFKIT_FUZZ_TARGET="${t}")
  target_link_libraries(fuzz_${t} PRIVATE sdfkit_io)
  target_compile_options(fuzz_${t} PRIVATE ${SDFKIT_FUZZ_FLAGS})
  target_link_options(fuzz_${t} PRIVATE -fsanitize=fuzzer,address,undefined)
endforeach()
add_custom_target(fuzz_all DEPENDS fuzz_scene fuzz_glb fuzz_gltf fuzz_obj fuzz_ply fuzz_stl fuzz_off fuzz_vdb)
