# `cmake --install build --prefix DIR` installs the static libraries, the public headers under
# include/sdfkit/, the sdfkit command, its man page (share/man/man1/sdfkit.1) and completion scripts, and lib/cmake/sdfkit/sdfkitConfig.cmake (+ version file)
# exporting sdfkit::sdfkit and one target per module (sdfkit::core ... sdfkit::query, sdfkit::pipeline).
include(GNUInstallDirs)
include(CMakePackageConfigHelpers)

set(SDFKIT_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/sdfkit)
set(_sdfkit_targets sdfkit_all)
foreach(m ${SDFKIT_MODULES})
  list(APPEND _sdfkit_targets sdfkit_${m})
endforeach()
install(TARGETS ${_sdfkit_targets} EXPORT sdfkitTargets
  ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR}
  LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR}
  INCLUDES DESTINATION ${CMAKE_INSTALL_INCLUDEDIR} ${CMAKE_INSTALL_INCLUDEDIR}/sdfkit)
install(TARGETS sdfkit sdfkit-core RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
# The man page and the completion scripts, generated at build time (apps/CMakeLists.txt).
install(FILES ${PROJECT_BINARY_DIR}/apps/sdfkit.1 DESTINATION ${CMAKE_INSTALL_MANDIR}/man1)
install(FILES ${PROJECT_BINARY_DIR}/apps/sdfkit.bash DESTINATION ${CMAKE_INSTALL_DATADIR}/bash-completion/completions
  RENAME sdfkit)
install(FILES ${PROJECT_BINARY_DIR}/apps/_sdfkit DESTINATION ${CMAKE_INSTALL_DATADIR}/zsh/vendor-completions)
# Public headers. The two that include OpenVDB's and CGAL's headers are internal to their TUs.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/lib/ DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}/sdfkit
  FILES_MATCHING PATTERN "*.h"
  PATTERN "vdb_access.h" EXCLUDE PATTERN "cgal_mesh.h" EXCLUDE PATTERN "mesh_steps.h" EXCLUDE)
install(EXPORT sdfkitTargets NAMESPACE sdfkit:: DESTINATION ${SDFKIT_CMAKE_DIR})

# Where this build found OpenVDB's find module (Debian ships only FindOpenVDB.cmake); the
# installed config looks there first, then in the usual places of the consumer's machine.
find_path(SDFKIT_OPENVDB_MODULE_DIR FindOpenVDB.cmake PATHS ${CMAKE_MODULE_PATH} NO_DEFAULT_PATH)
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/sdfkitConfig.cmake.in
  ${PROJECT_BINARY_DIR}/sdfkitConfig.cmake INSTALL_DESTINATION ${SDFKIT_CMAKE_DIR})
write_basic_package_version_file(${PROJECT_BINARY_DIR}/sdfkitConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/sdfkitConfig.cmake ${PROJECT_BINARY_DIR}/sdfkitConfigVersion.cmake
  DESTINATION ${SDFKIT_CMAKE_DIR})
