# kinrepair batch --slurm on a one-node Slurm started by the test itself (slurm_test.py): needs root and
# Debian's slurm-wlm and munge (scripts/install-deps.sh installs them for the tests); exit 77, "skipped:
# <why>", without them. Named *Slow: it repairs the real takes three times (about a minute on 2 cores).
find_package(Python3 3.8 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  return()
endif()
add_test(NAME SlurmSlow.ClusterRunEqualsLocalRun
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/slurm_test.py $<TARGET_FILE:kinrepair-cli>
                 ${CMAKE_CURRENT_BINARY_DIR}/work ${KINREPAIR_DATA_DIR})
set_tests_properties(SlurmSlow.ClusterRunEqualsLocalRun PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 1200)
