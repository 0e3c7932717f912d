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
  # The label is the executable, so that a build of some executables runs their tests
  # (ctest -L '^(test_core|test_io)$', scripts/sanitize.sh).
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT ${SDFKIT_TEST_TIMEOUT} LABELS ${name})
endfunction()
# Sanitized code runs 4-15 times slower (TSan: test_mesh's example-scene tests took over 600 s
# each on a busy 2-core machine), so sanitizer builds give each test five times as long.
if(SDFKIT_SANITIZE)
  set(SDFKIT_TEST_TIMEOUT 3000)
else()
  set(SDFKIT_TEST_TIMEOUT 600)
endif()

file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/tmp)

sdfkit_test(test_core SOURCES core/core_test.cpp LIBS sdfkit_core)
sdfkit_test(test_sdf SOURCES sdf/scene_test.cpp sdf/scene_errors_test.cpp sdf/scene_write_test.cpp sdf/builder_test.cpp LIBS sdfkit_eval)
sdfkit_test(test_eval SOURCES eval/program_test.cpp eval/catalogue_test.cpp eval/determinism_test.cpp
  eval/conformance_test.cpp LIBS sdfkit_eval)
# The conformance test runs the op formulas pointwise (eval/formulas.h) and compares them bitwise
# with the batch kernels: the same floating-point flags as the kernels.
set_source_files_properties(eval/conformance_test.cpp PROPERTIES COMPILE_OPTIONS "-fno-math-errno;-fno-trapping-math;-ffp-contract=off")
sdfkit_test(test_grid SOURCES grid/sample_test.cpp LIBS sdfkit_grid OpenVDB::openvdb TBB::tbb)
sdfkit_test(test_mesh SOURCES mesh/mesher_test.cpp mesh/contour_test.cpp mesh/postprocess_test.cpp mesh/qef_test.cpp LIBS sdfkit_mesh sdfkit_validate OpenVDB::openvdb TBB::tbb)
# Intersection-free meshes of every example scene (slow: one ctest test per scene, method, resolution).
sdfkit_test(test_mesh_intersections SOURCES mesh/intersection_free_test.cpp LIBS sdfkit_pipeline)
sdfkit_test(test_io SOURCES io/io_test.cpp io/plain_formats_test.cpp io/compact_gltf_test.cpp LIBS sdfkit_io TinyGLTF::TinyGLTF TBB::tbb OpenMeshCore)
sdfkit_test(test_cli SOURCES cli/cli_test.cpp LIBS sdfkit_io nlohmann_json::nlohmann_json)
add_dependencies(test_cli sdfkit)
# Compact glTF and the browser preview through node; the progress bar on a pseudo-terminal (.tools/: validator, three.js, puppeteer-core).
sdfkit_test(test_web_cli SOURCES cli/web_cli_test.cpp cli/progress_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_web_cli sdfkit)
sdfkit_test(test_reliability_cli SOURCES cli/reliability_cli_test.cpp LIBS nlohmann_json::nlohmann_json)
add_dependencies(test_reliability_cli sdfkit)
sdfkit_test(test_data_loss_cli SOURCES cli/data_loss_cli_test.cpp LIBS sdfkit_core)
add_dependencies(test_data_loss_cli sdfkit)
sdfkit_test(test_determinism_cli SOURCES cli/determinism_cli_test.cpp LIBS sdfkit_core)
add_dependencies(test_determinism_cli sdfkit)
sdfkit_test(test_render SOURCES render/render_test.cpp LIBS sdfkit_render TBB::tbb)
sdfkit_test(test_render_cli SOURCES cli/render_cli_test.cpp LIBS sdfkit_core nlohmann_json::nlohmann_json)
add_dependencies(test_render_cli sdfkit)
sdfkit_test(test_validate SOURCES validate/validate_test.cpp LIBS sdfkit_validate TBB::tbb)
# Collision queries: closed forms (query_test.cpp) and the meshed example scenes through CGAL's
# ray shooting (query_mesh_test.cpp, the only CGAL translation unit of the tests).
sdfkit_test(test_query SOURCES query/query_test.cpp query/query_mesh_test.cpp LIBS sdfkit_pipeline TBB::tbb CGAL::CGAL)
sdfkit_test(test_query_cli SOURCES cli/query_cli_test.cpp LIBS sdfkit_core nlohmann_json::nlohmann_json)
add_dependencies(test_query_cli sdfkit)
sdfkit_test(test_check_cli SOURCES cli/check_cli_test.cpp LIBS sdfkit_io nlohmann_json::nlohmann_json)
add_dependencies(test_check_cli sdfkit)
sdfkit_test(test_delivery_cli SOURCES cli/delivery_cli_test.cpp LIBS sdfkit_core nlohmann_json::nlohmann_json)
add_dependencies(test_delivery_cli sdfkit)

if(SDFKIT_BUILD_BENCH)
  add_subdirectory(bench)
endif()
sdfkit_test(test_fields SOURCES fields/mesh_nodes_test.cpp LIBS sdfkit_pipeline nlohmann_json::nlohmann_json)
add_dependencies(test_fields sdfkit)
# Tiled meshing (issue 16): tilings against the untiled mesh, plans, the welder.
sdfkit_test(test_tiles SOURCES pipeline/tiles_test.cpp LIBS sdfkit_pipeline)
sdfkit_test(test_tiles_cli SOURCES cli/tiles_cli_test.cpp LIBS sdfkit_core nlohmann_json::nlohmann_json)
add_dependencies(test_tiles_cli sdfkit)
# The same job over MPI ranks (mpirun on loopback): one process, 2 and 4 ranks give the same
# bytes; a killed rank fails the job and leaves no index.
add_test(NAME mpi_tiles COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/mpi_tiles_test.sh $<TARGET_FILE:sdfkit> ${PROJECT_SOURCE_DIR}
  ${CMAKE_CURRENT_BINARY_DIR}/tmp/mpi_tiles)
set_tests_properties(mpi_tiles PROPERTIES TIMEOUT 600)
sdfkit_test(test_pipeline SOURCES pipeline/pipeline_test.cpp pipeline/custom_test.cpp pipeline/resources_test.cpp pipeline/vertex_colors_test.cpp pipeline/thin_features_test.cpp LIBS sdfkit_pipeline nlohmann_json::nlohmann_json)
# Sequences with temporal reuse (36-frame orbits against the no-reuse frames).
sdfkit_test(test_render_sequence SOURCES pipeline/sequence_test.cpp LIBS sdfkit_pipeline)
add_dependencies(test_pipeline sdfkit)

# Fuzz regressions (tests/fuzz/regressions/<target>/): every saved input replayed through the
# harness of the fuzz targets, built here with the normal compiler and flags.
add_executable(fuzz_replay fuzz/harness.cpp fuzz/replay_main.cpp)
target_link_libraries(fuzz_replay PRIVATE sdfkit_io)
foreach(t scene glb gltf obj ply stl off vdb)
  file(GLOB _fuzz_inputs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/${t}/*)
  list(FILTER _fuzz_inputs EXCLUDE REGEX "README.md$")
  if(_fuzz_inputs)
    add_test(NAME fuzz_regressions_${t} COMMAND fuzz_replay ${t} ${CMAKE_CURRENT_SOURCE_DIR}/fuzz/regressions/${t})
    set_tests_properties(fuzz_regressions_${t} PROPERTIES TIMEOUT 900 LABELS fuzz_replay
      ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}/tmp")
  endif()
endforeach()
# The harness itself, on the example scenes (valid inputs: no finding).
add_test(NAME fuzz_harness_scenes COMMAND fuzz_replay scene ${PROJECT_SOURCE_DIR}/data/scenes)
set_tests_properties(fuzz_harness_scenes PROPERTIES LABELS fuzz_replay ENVIRONMENT "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}/tmp")

# Output bytes of example scenes against the hashes recorded before the library refactor.
add_test(NAME scene_hashes COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/cli/scene_hashes_test.sh $<TARGET_FILE:sdfkit> ${PROJECT_SOURCE_DIR})
set_tests_properties(scene_hashes PROPERTIES TIMEOUT 600)

# The bad-input corpus (tests/bad-inputs/expected.tsv) through the command line, in its own folder.
add_test(NAME bad_inputs COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/bad-inputs/run.sh $<TARGET_FILE:sdfkit> ${PROJECT_SOURCE_DIR}
                                 ${CMAKE_CURRENT_BINARY_DIR}/tmp/bad_inputs)
set_tests_properties(bad_inputs PROPERTIES TIMEOUT 600)

# The installed package: find_package(sdfkit) from examples/consumer, mesh closed.
add_test(NAME installed_package COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/package/package_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
set_tests_properties(installed_package PROPERTIES TIMEOUT 900)

# Every ```cpp block of docs/api.md is a program: extracted at configure time, compiled against
# the library and run (in its own directory, so the files it writes never collide).
set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/api.md)
file(READ ${PROJECT_SOURCE_DIR}/docs/api.md _api_doc)
# CMake lists split at ';' and group at '[...]': hide them while splitting into blocks.
string(REPLACE ";" "<SEMI>" _api_doc "${_api_doc}")
string(REPLACE "[" "<LB>" _api_doc "${_api_doc}")
string(REPLACE "]" "<RB>" _api_doc "${_api_doc}")
string(REGEX MATCHALL "```cpp\n[^`]*```" _api_blocks "${_api_doc}")
list(LENGTH _api_blocks _api_count)
if(_api_count LESS 3)
  message(FATAL_ERROR "docs/api.md: expected at least 3 cpp examples, found ${_api_count}")
endif()
set(_api_i 0)
foreach(_block IN LISTS _api_blocks)
  math(EXPR _api_i "${_api_i} + 1")
  string(REGEX REPLACE "^```cpp\n" "" _code "${_block}")
  string(REGEX REPLACE "```$" "" _code "${_code}")
  string(REPLACE "<SEMI>" ";" _code "${_code}")
  string(REPLACE "<LB>" "[" _code "${_code}")
  string(REPLACE "<RB>" "]" _code "${_code}")
  set(_src ${CMAKE_CURRENT_BINARY_DIR}/api_examples/api_example_${_api_i}.cpp)
  file(WRITE ${_src}.new "// Extracted from docs/api.md (example ${_api_i}); do not edit.\n${_code}")
  file(COPY_FILE ${_src}.new ${_src} ONLY_IF_DIFFERENT)
  add_executable(api_example_${_api_i} ${_src})
  target_link_libraries(api_example_${_api_i} PRIVATE sdfkit::sdfkit)
  file(MAKE_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/api_examples/run_${_api_i})
  add_test(NAME api_example_${_api_i} COMMAND api_example_${_api_i}
           WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}/api_examples/run_${_api_i})
endforeach()

# Docs that cannot drift (issue 18): every command block of README.md and docs/*.md runs, in a
# folder of its own, and the figures its doc-check comment names are compared with what the
# command prints (tests/docs/check_doc_commands.py, docs/testing.md); blocks without a comment
# fail. 24-47 s in all on the 2-core machine (load-dependent). docs_checker: the checker's own failures.
if(DEFINED Python_EXECUTABLE)
  set(_docs_python ${Python_EXECUTABLE})
else()
  set(_docs_python python3)
endif()
# One test per document (docs_commands.<name>), so that ctest spreads them over its jobs and no
# single test holds the whole 40-second set on a loaded machine (one run of ctest -j8 on 2 busy
# cores timed the single test out at 300 s); docs_commands.count: the scanner finds them all.
file(GLOB _docs_md CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/docs/*.md)
set(_docs_tests docs_checker docs_commands.count)
foreach(_doc ${PROJECT_SOURCE_DIR}/README.md ${_docs_md})
  file(RELATIVE_PATH _doc_rel ${PROJECT_SOURCE_DIR} ${_doc})
  get_filename_component(_doc_name ${_doc} NAME_WE)
  add_test(NAME docs_commands.${_doc_name} COMMAND ${_docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_doc_commands.py
           --binary $<TARGET_FILE:sdfkit> --source ${PROJECT_SOURCE_DIR} --build ${PROJECT_BINARY_DIR} --doc ${_doc_rel})
  list(APPEND _docs_tests docs_commands.${_doc_name})
endforeach()
add_test(NAME docs_commands.count COMMAND ${_docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/docs/check_doc_commands.py
         --binary $<TARGET_FILE:sdfkit> --source ${PROJECT_SOURCE_DIR} --list --min-commands 40)
add_test(NAME docs_checker COMMAND ${_docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/docs/test_check_doc_commands.py)
set_tests_properties(${_docs_tests} PROPERTIES TIMEOUT 900 ENVIRONMENT
  "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}/tmp;SDFKIT_BINARY=$<TARGET_FILE:sdfkit>;SDFKIT_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1")

# Every plain writer (STL, PLY, OBJ, OFF) read back by a second, independent reader: Debian's
# python3-meshio, and numpy records for binary PLY (tests/io/meshio_readback.py says why).
add_test(NAME meshio_readback COMMAND ${_docs_python} ${CMAKE_CURRENT_SOURCE_DIR}/io/meshio_readback.py)
set_tests_properties(meshio_readback PROPERTIES TIMEOUT 300 ENVIRONMENT
  "TMPDIR=${CMAKE_CURRENT_BINARY_DIR}/tmp;SDFKIT_BINARY=$<TARGET_FILE:sdfkit>;SDFKIT_SOURCE_DIR=${PROJECT_SOURCE_DIR};PYTHONDONTWRITEBYTECODE=1;PYTHONWARNINGS=ignore::FutureWarning")

# The Python module (python/): its own tests, and the docs' defaults against the node table.
if(SDFKIT_WITH_PYTHON)
  foreach(t test_module test_custom test_mesh_nodes test_docs_defaults test_docs_examples test_queries test_tiles)
    add_test(NAME python_${t} COMMAND ${Python_EXECUTABLE} -m pytest -q -p no:cacheprovider ${CMAKE_CURRENT_SOURCE_DIR}/python/${t}.py)
    set_tests_properties(python_${t} PROPERTIES TIMEOUT 600 ENVIRONMENT
      "PYTHONPATH=${PROJECT_BINARY_DIR}/python;SDFKIT_SOURCE_DIR=${PROJECT_SOURCE_DIR};SDFKIT_BINARY=$<TARGET_FILE:sdfkit>;PYTHONDONTWRITEBYTECODE=1")
  endforeach()
  add_dependencies(test_pipeline _sdfkit)
  add_test(NAME python_pip_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/python/pip_install_test.sh ${PROJECT_BINARY_DIR} ${PROJECT_SOURCE_DIR})
  # RUN_SERIAL: it runs `cmake --build` on this tree (a no-op after the build, but never while
  # other tests use the module).
  set_tests_properties(python_pip_install PROPERTIES TIMEOUT 600 RUN_SERIAL TRUE)
endif()

# TSan builds only (scripts/sanitize.sh): does ThreadSanitizer, with tests/sanitizers/tsan.supp,
# still report a race between two pieces of a core::parallelFor loop, and not the hand-off of
# data into and out of one? (docs/testing.md, "Sanitizers")
if(SDFKIT_SANITIZE MATCHES "thread")
  add_executable(tsan_canary sanitizers/tsan_canary.cpp)
  target_include_directories(tsan_canary PRIVATE ${PROJECT_SOURCE_DIR}/lib)
  target_link_libraries(tsan_canary PRIVATE sdfkit_core OpenVDB::openvdb TBB::tbb)  # with core/tsan_tbb.cpp's waits
  set(_tsan_env "TSAN_OPTIONS=suppressions=${CMAKE_CURRENT_SOURCE_DIR}/sanitizers/tsan.supp:halt_on_error=1:report_signal_unsafe=0")
  add_test(NAME tsan_canary_clean COMMAND tsan_canary clean)
  add_test(NAME tsan_canary_race COMMAND tsan_canary race)
  add_test(NAME tsan_canary_shared_accessor COMMAND tsan_canary shared-accessor)
  set_tests_properties(tsan_canary_clean tsan_canary_race tsan_canary_shared_accessor PROPERTIES
                       LABELS tsan_canary ENVIRONMENT "${_tsan_env}")
  set_tests_properties(tsan_canary_race PROPERTIES PASS_REGULAR_EXPRESSION "WARNING: ThreadSanitizer: data race.*tsan_canary.cpp")
  set_tests_properties(tsan_canary_shared_accessor PROPERTIES
                       PASS_REGULAR_EXPRESSION "WARNING: ThreadSanitizer: data race.*ValueAccessor.*tsan_canary.cpp")
endif()

# Every parallel loop goes through lib/core/parallel.h (what the TSan build relies on).
add_test(NAME lint_parallel_loops COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/lint/parallel_loops.sh ${PROJECT_SOURCE_DIR})
