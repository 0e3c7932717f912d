add_executable(sdfkit-core sdfkit/main.cpp sdfkit/commands.cpp sdfkit/render_command.cpp sdfkit/check_command.cpp sdfkit/eval_command.cpp sdfkit/query_command.cpp
  sdfkit/output_path.cpp sdfkit/cli_docs.cpp)
target_link_libraries(sdfkit-core PRIVATE sdfkit_pipeline CLI11::CLI11)
# `sdfkit` is a static launcher that sets malloc's huge-page tunables and execs sdfkit-core.
add_executable(sdfkit sdfkit/launcher.cpp)
# The sanitizer runtimes cannot be linked statically: sanitizer builds link it dynamically.
if(NOT SDFKIT_SANITIZE)
  target_link_options(sdfkit PRIVATE -static)
endif()
add_dependencies(sdfkit sdfkit-core)
