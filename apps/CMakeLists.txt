add_executable(sdfkit sdfkit/main.cpp sdfkit/commands.cpp sdfkit/eval_command.cpp)
target_link_libraries(sdfkit PRIVATE sdfkit_io CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb)
