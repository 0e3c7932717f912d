cmake_minimum_required(VERSION 3.20)
project(sdfkit VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_POSITION_INDEPENDENT_CODE ON)
if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "" FORCE)
endif()

option(SDFKIT_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SDFKIT_BUILD_BENCH "Build the Google Benchmark targets" ON)
option(SDFKIT_WERROR "Treat compiler warnings as errors" OFF)
option(SDFKIT_WITH_PYTHON "Build the Python module (pybind11-dev, python3-numpy)" ON)
# Sanitizer builds (make sanitize; docs/testing.md): "address,undefined" or "thread". Every
# sdfkit target is instrumented; Debian's OpenVDB, TBB, OpenMesh and CGAL binaries are not.
set(SDFKIT_SANITIZE "" CACHE STRING "Build with -fsanitize=<value> (address,undefined | thread)")
# libFuzzer targets (make fuzz; tests/fuzz/): needs clang (Debian's clang-14, libclang-rt-14-dev).
# Every sdfkit target is built with -fsanitize=fuzzer-no-link,address,undefined.
option(SDFKIT_FUZZ "Build the libFuzzer targets in tests/fuzz (clang only)" OFF)
# Debian's interpreter (its python3-numpy), not a python3 that happens to come first on PATH.
if(NOT DEFINED Python_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python_EXECUTABLE /usr/bin/python3)
endif()

find_program(CCACHE_PROGRAM ccache)
if(CCACHE_PROGRAM)
  set(CMAKE_CXX_COMPILER_LAUNCHER ${CCACHE_PROGRAM})
endif()

# Debian ships only FindOpenVDB.cmake; it sets BUILD_SHARED_LIBS ON in our scope,
# so every library below is declared STATIC explicitly.
list(APPEND CMAKE_MODULE_PATH /usr/lib/x86_64-linux-gnu/cmake/OpenVDB)
find_package(OpenVDB REQUIRED)
find_package(TBB REQUIRED)
find_package(glm REQUIRED)
find_package(nlohmann_json REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(OpenMesh REQUIRED)
find_package(TinyGLTF REQUIRED)
find_package(meshoptimizer REQUIRED)
find_package(CGAL REQUIRED)
find_package(Threads REQUIRED)

# Warnings live on an interface target that every sdfkit target links privately (never exported).
# A switch over an enum without a default must name every value: a node type or op added
# without its case is a compile error (lib/eval, lib/render have no default: over Op or NodeType).
add_library(sdfkit_warnings INTERFACE)
target_compile_options(sdfkit_warnings INTERFACE -Wall -Wextra -Wno-unused-parameter -Wswitch -Werror=switch
  $<$<BOOL:${SDFKIT_WERROR}>:-Werror>)
link_libraries($<BUILD_INTERFACE:sdfkit_warnings>)

if(SDFKIT_FUZZ)
  if(NOT CMAKE_CXX_COMPILER_ID MATCHES "Clang")
    message(FATAL_ERROR "SDFKIT_FUZZ needs clang (configure with CXX=clang++-14)")
  endif()
  # Only the code the fuzz targets test is instrumented (coverage, ASan, UBSan): the readers,
  # the scene parser and compiler (the source list below lib/). The kernels, the sampler and the
  # meshers are linked but never run, and instrumenting them would triple the build.
  set(SDFKIT_FUZZ_FLAGS -fsanitize=fuzzer-no-link,address,undefined -fno-sanitize-recover=undefined -fno-omit-frame-pointer)
elseif(SDFKIT_SANITIZE)
  add_compile_options(-fsanitize=${SDFKIT_SANITIZE} -fno-omit-frame-pointer -fno-sanitize-recover=undefined -g)
  add_link_options(-fsanitize=${SDFKIT_SANITIZE})
  add_compile_definitions(SDFKIT_SANITIZED)
endif()

add_subdirectory(lib)
if(SDFKIT_FUZZ)
  set(_fuzzed sdf/node.cpp sdf/scene_json.cpp eval/compile.cpp grid/vdb_file.cpp io/mesh_file.cpp io/gltf.cpp io/plain_io.cpp io/plain_readers.cpp)
  list(TRANSFORM _fuzzed PREPEND ${PROJECT_SOURCE_DIR}/lib/)
  set_property(SOURCE ${_fuzzed} DIRECTORY ${PROJECT_SOURCE_DIR}/lib APPEND PROPERTY COMPILE_OPTIONS ${SDFKIT_FUZZ_FLAGS})
endif()
add_subdirectory(apps)
include(cmake/package.cmake)
if(SDFKIT_WITH_PYTHON)
  add_subdirectory(python)
endif()
if(SDFKIT_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(SDFKIT_FUZZ)
  add_subdirectory(tests/fuzz)
endif()
