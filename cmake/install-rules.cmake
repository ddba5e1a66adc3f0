# Install rules for the header-only package: the include/ tree, the exported
# INTERFACE target, and a relocatable config + version file. src/ (the
# simulation harness) is deliberately not installed.

include(CMakePackageConfigHelpers)
include(GNUInstallDirs)

# Architecture-independent package: put the CMake files under share/.
set(MPC_INSTALL_CMAKEDIR
    "${CMAKE_INSTALL_DATADIR}/mpc"
    CACHE STRING "Install directory for mpc's CMake package files, relative to the prefix")
mark_as_advanced(MPC_INSTALL_CMAKEDIR)

# Must match $<INSTALL_INTERFACE:include> on the target.
install(
  DIRECTORY "${PROJECT_SOURCE_DIR}/include/"
  DESTINATION include
  COMPONENT mpc_Development)

# The include directory is already on the target ($<INSTALL_INTERFACE:include>).
install(TARGETS mpc EXPORT mpcTargets)

write_basic_package_version_file(
  "${PROJECT_BINARY_DIR}/mpcConfigVersion.cmake"
  COMPATIBILITY SameMinorVersion
  ARCH_INDEPENDENT)

configure_package_config_file(
  "${PROJECT_SOURCE_DIR}/cmake/mpcConfig.cmake.in"
  "${PROJECT_BINARY_DIR}/mpcConfig.cmake"
  INSTALL_DESTINATION "${MPC_INSTALL_CMAKEDIR}")

install(
  FILES "${PROJECT_BINARY_DIR}/mpcConfig.cmake"
        "${PROJECT_BINARY_DIR}/mpcConfigVersion.cmake"
  DESTINATION "${MPC_INSTALL_CMAKEDIR}"
  COMPONENT mpc_Development)

install(
  EXPORT mpcTargets
  NAMESPACE mpc::
  DESTINATION "${MPC_INSTALL_CMAKEDIR}"
  COMPONENT mpc_Development)
