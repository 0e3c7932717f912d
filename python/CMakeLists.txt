# The Python module: python/sdfkit (package) + _sdfkit (pybind11, Debian's pybind11-dev), for
# Debian's python3 and python3-numpy. `make python` builds it into build/python/sdfkit; use it with
#   PYTHONPATH=build/python /usr/bin/python3 -c "import sdfkit"
set(PYBIND11_FINDPYTHON ON)
find_package(Python 3 REQUIRED COMPONENTS Interpreter Development.Module)
find_package(pybind11 CONFIG REQUIRED)
pybind11_add_module(_sdfkit MODULE module.cpp)
target_link_libraries(_sdfkit PRIVATE sdfkit_pipeline)
set(SDFKIT_PYTHON_DIR ${PROJECT_BINARY_DIR}/python/sdfkit)
set_target_properties(_sdfkit PROPERTIES LIBRARY_OUTPUT_DIRECTORY ${SDFKIT_PYTHON_DIR})
# The package's Python part, copied whenever it changes (a dependency of _sdfkit, so that
# `make python` and the tests always see the current one).
add_custom_command(OUTPUT ${SDFKIT_PYTHON_DIR}/__init__.py
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/sdfkit/__init__.py ${SDFKIT_PYTHON_DIR}/__init__.py
  DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/sdfkit/__init__.py)
add_custom_target(sdfkit_python_files ALL DEPENDS ${SDFKIT_PYTHON_DIR}/__init__.py)
add_dependencies(_sdfkit sdfkit_python_files)
