add_executable(sdfkit-core sdfkit/main.cpp sdfkit/commands.cpp sdfkit/render_command.cpp sdfkit/check_command.cpp sdfkit/eval_command.cpp sdfkit/query_command.cpp sdfkit/progress_bar.cpp
  sdfkit/output_path.cpp sdfkit/cli_docs.cpp sdfkit/mpi_run.cpp)
target_link_libraries(sdfkit-core PRIVATE sdfkit_pipeline CLI11::CLI11)
# MPI (docs/scale-out.md): `mpirun -np R sdfkit mesh ... --tiles ...` when Debian's libopenmpi-dev
# is installed (scripts/install-deps.sh installs it); -DSDFKIT_WITH_MPI=OFF builds without.
option(SDFKIT_WITH_MPI "Build sdfkit mesh --tiles with MPI ranks" ON)
if(SDFKIT_WITH_MPI)
  set(MPI_CXX_SKIP_MPICXX ON)
  find_package(MPI COMPONENTS CXX)
  if(MPI_CXX_FOUND)
    target_compile_definitions(sdfkit-core PRIVATE SDFKIT_HAVE_MPI=1)
    target_link_libraries(sdfkit-core PRIVATE MPI::MPI_CXX nlohmann_json::nlohmann_json)
  else()
    message(WARNING "SDFKIT_WITH_MPI: no MPI found (apt-get install libopenmpi-dev); building without MPI")
  endif()
endif()
# `sdfkit` is a static launcher that sets malloc's huge-page tunables and execs sdfkit-core.
add_executable(sdfkit sdfkit/launcher.cpp)
# The sanitizer runtimes cannot be linked statically: sanitizer builds link it dynamically.
if(NOT SDFKIT_SANITIZE)
  target_link_options(sdfkit PRIVATE -static)
endif()
add_dependencies(sdfkit sdfkit-core)

# Generated from the command line's definition at build time (sdfkit man / completion): the man
# page and the completion scripts, installed with the package (cmake/package.cmake).
set(SDFKIT_GENERATED_DOCS ${CMAKE_CURRENT_BINARY_DIR}/sdfkit.1 ${CMAKE_CURRENT_BINARY_DIR}/sdfkit.bash
  ${CMAKE_CURRENT_BINARY_DIR}/_sdfkit)
add_custom_command(OUTPUT ${SDFKIT_GENERATED_DOCS}
  COMMAND sh -c "\"$1\" man > sdfkit.1 && \"$1\" completion bash > sdfkit.bash && \"$1\" completion zsh > _sdfkit"
          sh $<TARGET_FILE:sdfkit-core>
  WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
  DEPENDS sdfkit-core
  COMMENT "Generating the sdfkit man page and completion scripts" VERBATIM)
add_custom_target(sdfkit-docs ALL DEPENDS ${SDFKIT_GENERATED_DOCS})
