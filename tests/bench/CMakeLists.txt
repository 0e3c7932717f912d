find_package(benchmark REQUIRED)
# Micro benchmarks (Google Benchmark). Run: build/tests/bench/sdfkit_bench
add_executable(sdfkit_bench bench_main.cpp)
target_link_libraries(sdfkit_bench PRIVATE sdfkit_io benchmark::benchmark TBB::tbb)
target_compile_definitions(sdfkit_bench PRIVATE SDFKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Meshing quality figures for docs/meshing.md.
add_executable(sdfkit_mesh_quality mesh_quality.cpp)
target_link_libraries(sdfkit_mesh_quality PRIVATE sdfkit_mesh)
target_include_directories(sdfkit_mesh_quality PRIVATE ${PROJECT_SOURCE_DIR}/tests/common)
target_compile_definitions(sdfkit_mesh_quality PRIVATE SDFKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# Collision queries per second on one core, for docs/benchmarks.md.
add_executable(sdfkit_query_bench query_bench.cpp)
target_link_libraries(sdfkit_query_bench PRIVATE sdfkit_query benchmark::benchmark TBB::tbb)
target_compile_definitions(sdfkit_query_bench PRIVATE SDFKIT_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
