# `kinrepair batch` from the command line (batch_cli_test.py; its library parts are in kinrepair_tests,
# tests/batch/batch_test.cc). CliBatch.*: small made takes, a few seconds each. CliBatchSlow.*: the real
# takes of KINREPAIR_DATA_DIR, repaired several times (skipped, exit 77, without them).
# index_sorts_in_chromium: the summary page's table sorted in headless chromium (skipped without it).
find_package(Python3 3.8 COMPONENTS Interpreter)
if(NOT Python3_Interpreter_FOUND)
  message(STATUS "kinrepair batch CLI tests: skipped (no python3)")
  return()
endif()
# setup: the walker's subject the other cases repair with (calibrated once; a fixture).
add_test(NAME CliBatch.setup
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/batch_cli_test.py setup
                 $<TARGET_FILE:kinrepair-cli> ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(CliBatch.setup PROPERTIES FIXTURES_SETUP batch_subject TIMEOUT 120)
foreach(case resume_skip_fail_retry redo_what_changed neural_model_in_key another_batch_holds_a_take gltf manifest
             bad_input slurm_scripts
             index_sorts_in_chromium)
  add_test(NAME CliBatch.${case}
           COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/batch_cli_test.py ${case}
                   $<TARGET_FILE:kinrepair-cli> ${CMAKE_CURRENT_BINARY_DIR}/work ${KINREPAIR_DATA_DIR})
  set_tests_properties(CliBatch.${case} PROPERTIES TIMEOUT 120 SKIP_RETURN_CODE 77 FIXTURES_REQUIRED batch_subject)
endforeach()
add_test(NAME CliBatchSlow.killed_twice_equals_uninterrupted
         COMMAND ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/batch_cli_test.py killed_twice_equals_uninterrupted
                 $<TARGET_FILE:kinrepair-cli> ${CMAKE_CURRENT_BINARY_DIR}/work ${KINREPAIR_DATA_DIR})
set_tests_properties(CliBatchSlow.killed_twice_equals_uninterrupted PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 900)
