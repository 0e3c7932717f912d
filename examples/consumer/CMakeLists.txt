# A project that uses an installed sdfkit:
#   cmake --install build --prefix /opt/sdfkit
#   cmake -S examples/consumer -B consumer-build -DCMAKE_PREFIX_PATH=/opt/sdfkit && cmake --build consumer-build
cmake_minimum_required(VERSION 3.20)
project(sdfkit_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(sdfkit 0.1 REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE sdfkit::sdfkit)

# One module alone: the evaluator (and what it depends on: sdf, core), no OpenVDB or CGAL.
add_executable(consumer_eval eval_only.cpp)
target_link_libraries(consumer_eval PRIVATE sdfkit::eval)
