add_executable(sdfkit sdfkit/main.cpp sdfkit/commands.cpp sdfkit/render_command.cpp sdfkit/check_command.cpp sdfkit/eval_command.cpp)
target_link_libraries(sdfkit PRIVATE sdfkit_io sdfkit_render sdfkit_validate CLI11::CLI11 nlohmann_json::nlohmann_json TBB::tbb)
