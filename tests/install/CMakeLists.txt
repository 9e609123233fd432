# docs/library.md kept true: the library installed into a temporary prefix (cmake --install), the
# example examples/repair_take configured against it with find_package(kinrepair), built, and run on a
# take that the installed CLI made and broke. Not in sanitizer or fuzzer builds: the installed package
# carries no -fsanitize flags for the example's own link.
if(KINREPAIR_INSTALL AND NOT KINREPAIR_SANITIZE AND NOT KINREPAIR_BUILD_FUZZERS)
  set(launcher_arg "")
  if(CMAKE_CXX_COMPILER_LAUNCHER)
    set(launcher_arg "-DLAUNCHER=${CMAKE_CXX_COMPILER_LAUNCHER}")
  endif()
  add_test(NAME Install.ExampleAgainstThePackage
    COMMAND ${CMAKE_COMMAND}
      -DBUILD_DIR=${PROJECT_BINARY_DIR}
      -DEXAMPLE_DIR=${PROJECT_SOURCE_DIR}/examples/repair_take
      -DWORK_DIR=${CMAKE_CURRENT_BINARY_DIR}/work
      -DGENERATOR=${CMAKE_GENERATOR}
      -DCXX=${CMAKE_CXX_COMPILER}
      ${launcher_arg}
      -P ${CMAKE_CURRENT_SOURCE_DIR}/install_example.cmake)
  set_tests_properties(Install.ExampleAgainstThePackage PROPERTIES TIMEOUT 600)
endif()
