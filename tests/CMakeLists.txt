find_package(GTest REQUIRED)
include(GoogleTest)

# One test executable per module, mirroring lib/.
function(sdfkit_test name)
  cmake_parse_arguments(T "" "" "SOURCES;LIBS" ${ARGN})
  add_executable(${name} ${T_SOURCES})
  target_link_libraries(${name} PRIVATE ${T_LIBS} GTest::gtest GTest::gtest_main)
  target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR}/common)
  target_compile_definitions(${name} PRIVATE
    SDFKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
    SDFKIT_BINARY="$<TARGET_FILE:sdfkit>"
    SDFKIT_TEST_TMP="${CMAKE_CURRENT_BINARY_DIR}/tmp")
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 600)
endfunction()

file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)

sdfkit_test(test_core SOURCES core/core_test.cpp LIBS sdfkit_core)
sdfkit_test(test_sdf SOURCES sdf/scene_test.cpp LIBS sdfkit_sdf)
sdfkit_test(test_eval SOURCES eval/program_test.cpp eval/catalogue_test.cpp eval/determinism_test.cpp LIBS sdfkit_eval)
sdfkit_test(test_grid SOURCES grid/sample_test.cpp LIBS sdfkit_grid OpenVDB::openvdb TBB::tbb)
sdfkit_test(test_mesh SOURCES mesh/mesher_test.cpp mesh/contour_test.cpp mesh/postprocess_test.cpp mesh/qef_test.cpp LIBS sdfkit_mesh OpenVDB::openvdb TBB::tbb)
sdfkit_test(test_io SOURCES io/io_test.cpp LIBS sdfkit_io TinyGLTF::TinyGLTF)
sdfkit_test(test_cli SOURCES cli/cli_test.cpp LIBS sdfkit_io nlohmann_json::nlohmann_json)
add_dependencies(test_cli sdfkit)
sdfkit_test(test_render SOURCES render/render_test.cpp LIBS sdfkit_render TBB::tbb)
sdfkit_test(test_render_cli SOURCES cli/render_cli_test.cpp LIBS sdfkit_core nlohmann_json::nlohmann_json)
add_dependencies(test_render_cli sdfkit)
sdfkit_test(test_validate SOURCES validate/validate_test.cpp LIBS sdfkit_validate TBB::tbb)
sdfkit_test(test_check_cli SOURCES cli/check_cli_test.cpp LIBS sdfkit_io nlohmann_json::nlohmann_json)
add_dependencies(test_check_cli sdfkit)

if(SDFKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()

# Output bytes of example scenes against the hashes recorded before the library refactor.
add_test(NAME scene_hashes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/scene_hashes_test.sh $<TARGET_FILE:sdfkit> ${PROJECT_SOURCE_DIR})
set_tests_properties(scene_hashes PROPERTIES TIMEOUT 600)
