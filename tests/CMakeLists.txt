find_package(GTest REQUIRED)
include(GoogleTest)

# One test binary for the whole suite: one link, fast to build; ctest still sees each test.
file(GLOB_RECURSE KINREPAIR_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_test.cc)
add_executable(kinrepair_tests ${KINREPAIR_TEST_SOURCES} test_support.cc)
# The tests themselves at -O1 whatever the build type (after its -O3, so it wins): they are not timed
# (benchmarks are), they spend their time in the library, which keeps the build's flags, and their
# compile is a third of a Release build (3m41 -> 2m46 on 2 cores; the suite's run time the same, 57 s).
target_compile_options(kinrepair_tests PRIVATE -O1)
target_include_directories(kinrepair_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(kinrepair_tests PRIVATE kinrepair GTest::gtest GTest::gmock GTest::gtest_main nlohmann_json::nlohmann_json
  TinyGLTF::TinyGLTF)  # the glTF tests read the .glb back with its loader
target_compile_definitions(kinrepair_tests PRIVATE
  KINREPAIR_DATA_DIR="${KINREPAIR_DATA_DIR}"
  KINREPAIR_CLI_PATH="$<TARGET_FILE:kinrepair-cli>")
add_dependencies(kinrepair_tests kinrepair-cli)
gtest_discover_tests(kinrepair_tests DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 300)
# No module folder includes one that includes it back (README "Architecture"); the fixture has a cycle,
# so the check must fail on it.
add_test(NAME include_cycles COMMAND ${CMAKE_COMMAND} -DROOT=${PROJECT_SOURCE_DIR}
         -P ${PROJECT_SOURCE_DIR}/cmake/check_include_cycles.cmake)
add_test(NAME include_cycles_fixture COMMAND ${CMAKE_COMMAND} -DROOT=${CMAKE_CURRENT_SOURCE_DIR}/include_cycles
         -P ${PROJECT_SOURCE_DIR}/cmake/check_include_cycles.cmake)
set_tests_properties(include_cycles_fixture PROPERTIES PASS_REGULAR_EXPRESSION "a -> b -> a")
add_subdirectory(gltf)  # the glTF viewer tests' cases and fixture (run by browser/ and blender/)
add_subdirectory(browser)  # the HTML report in headless chromium (skipped without it)
add_subdirectory(blender)  # Blender's BVH and glTF importers on our files (skipped without blender)
add_subdirectory(install)  # cmake --install, then examples/repair_take built against the package

# The neural suite alone (its tests are also in kinrepair_tests): a quick target while working on
# src/neural, not built by default. build/tests/kinrepair_neural_tests --gtest_filter=Neural*
file(GLOB KINREPAIR_NEURAL_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/neural/*_test.cc)
add_executable(kinrepair_neural_tests EXCLUDE_FROM_ALL ${KINREPAIR_NEURAL_TEST_SOURCES} test_support.cc)
target_include_directories(kinrepair_neural_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR} ${CMAKE_SOURCE_DIR}/src)
target_link_libraries(kinrepair_neural_tests PRIVATE kinrepair GTest::gtest GTest::gtest_main nlohmann_json::nlohmann_json)
target_compile_definitions(kinrepair_neural_tests PRIVATE
  KINREPAIR_DATA_DIR="${KINREPAIR_DATA_DIR}"
  KINREPAIR_CLI_PATH="$<TARGET_FILE:kinrepair-cli>")
add_subdirectory(batch)    # kinrepair batch: local runs, resuming, kills, the Slurm scripts
add_subdirectory(slurm)    # kinrepair batch on a one-node Slurm started here (skipped without slurm-wlm, munge)
