# `cmake --install build [--prefix DIR]`: the static library, its public headers (include/kinrepair),
# the kinrepair CLI, the shipped neural models and a CMake package, so that another project finds it with
#   find_package(kinrepair 0.1 REQUIRED)
#   target_link_libraries(my_tool PRIVATE kinrepair::kinrepair)
# (docs/library.md; examples/repair_take builds this way in the test Install.ExampleAgainstThePackage).
include(CMakePackageConfigHelpers)

set(KINREPAIR_CMAKE_DIR ${CMAKE_INSTALL_LIBDIR}/cmake/kinrepair)

install(TARGETS kinrepair EXPORT kinrepairTargets ARCHIVE DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(TARGETS kinrepair-cli RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(DIRECTORY ${PROJECT_SOURCE_DIR}/include/kinrepair DESTINATION ${CMAKE_INSTALL_INCLUDEDIR}
  FILES_MATCHING PATTERN "*.h")
# The library looks for them in the source tree's models/ unless KINREPAIR_MODEL_DIR is set
# (include/kinrepair/neural/model.h): point it here when the source tree is gone.
install(DIRECTORY ${PROJECT_SOURCE_DIR}/models/ DESTINATION ${CMAKE_INSTALL_DATADIR}/kinrepair/models
  FILES_MATCHING PATTERN "*.krnn")

install(EXPORT kinrepairTargets NAMESPACE kinrepair:: DESTINATION ${KINREPAIR_CMAKE_DIR})
configure_package_config_file(${PROJECT_SOURCE_DIR}/cmake/kinrepairConfig.cmake.in
  ${PROJECT_BINARY_DIR}/kinrepairConfig.cmake INSTALL_DESTINATION ${KINREPAIR_CMAKE_DIR})
# 0.x: a minor version may change the API, so only the same major.minor is compatible.
write_basic_package_version_file(${PROJECT_BINARY_DIR}/kinrepairConfigVersion.cmake
  VERSION ${PROJECT_VERSION} COMPATIBILITY SameMinorVersion)
install(FILES ${PROJECT_BINARY_DIR}/kinrepairConfig.cmake ${PROJECT_BINARY_DIR}/kinrepairConfigVersion.cmake
  DESTINATION ${KINREPAIR_CMAKE_DIR})
