# Run by the test Install.ExampleAgainstThePackage (tests/install/CMakeLists.txt):
#   cmake -DBUILD_DIR=... -DEXAMPLE_DIR=... -DWORK_DIR=... -DGENERATOR=... -DCXX=... [-DLAUNCHER=...] -P install_example.cmake
function(run what)
  execute_process(COMMAND ${ARGN} RESULT_VARIABLE rc OUTPUT_VARIABLE out ERROR_VARIABLE err)
  if(NOT rc EQUAL 0)
    message(FATAL_ERROR "${what} failed (${rc}):\n${ARGN}\n${out}\n${err}")
  endif()
  set(last_output "${out}" PARENT_SCOPE)
endfunction()

file(REMOVE_RECURSE ${WORK_DIR})
file(MAKE_DIRECTORY ${WORK_DIR})
set(prefix ${WORK_DIR}/prefix)

run("cmake --install" ${CMAKE_COMMAND} --install ${BUILD_DIR} --prefix ${prefix})
foreach(f lib/cmake/kinrepair/kinrepairConfig.cmake lib/cmake/kinrepair/kinrepairConfigVersion.cmake
          include/kinrepair/repair/repair.h bin/kinrepair share/kinrepair/models/cmu41.krnn)
  if(NOT EXISTS ${prefix}/${f})
    message(FATAL_ERROR "not installed: ${prefix}/${f}")
  endif()
endforeach()

set(configure_args -S ${EXAMPLE_DIR} -B ${WORK_DIR}/build -G ${GENERATOR} -DCMAKE_BUILD_TYPE=Release
    -DCMAKE_PREFIX_PATH=${prefix} -DCMAKE_CXX_COMPILER=${CXX})
if(LAUNCHER)
  list(APPEND configure_args -DCMAKE_CXX_COMPILER_LAUNCHER=${LAUNCHER})
endif()
run("configuring the example" ${CMAKE_COMMAND} ${configure_args})
run("building the example" ${CMAKE_COMMAND} --build ${WORK_DIR}/build)

# A take with known markers (the cmu41 template walking), broken the way real sessions break.
set(cli ${prefix}/bin/kinrepair)
run("kinrepair synth" ${cli} -q synth --template cmu41 --frames 600 -o ${WORK_DIR}/clean.c3d)
run("kinrepair corrupt" ${cli} -q corrupt ${WORK_DIR}/clean.c3d -o ${WORK_DIR}/broken.c3d
    --truth ${WORK_DIR}/truth.json --seed 1)
run("the example" ${WORK_DIR}/build/repair_take ${WORK_DIR}/broken.c3d ${WORK_DIR}/repaired.c3d)
message(STATUS "example: ${last_output}")
if(NOT last_output MATCHES "repaired.c3d: [1-9][0-9]* intervals repaired, subject calibrated from the take")
  message(FATAL_ERROR "unexpected output of the example: ${last_output}")
endif()
run("kinrepair info of the repaired take" ${cli} info ${WORK_DIR}/repaired.c3d --json)
if(NOT last_output MATCHES "\"frames\": 600")
  message(FATAL_ERROR "the repaired take is not a 600-frame take: ${last_output}")
endif()
