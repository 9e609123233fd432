# The Python module kinrepair (docs/python.md): build/python/kinrepair.*.so, imported with
#   PYTHONPATH=build/python python3 -c "import kinrepair"
# NO_EXTRAS: no LTO link (minutes on 2 cores, for a thin binding layer).
pybind11_add_module(kinrepair_python MODULE NO_EXTRAS kinrepair_module.cc)
set_target_properties(kinrepair_python PROPERTIES OUTPUT_NAME kinrepair
  LIBRARY_OUTPUT_DIRECTORY ${PROJECT_BINARY_DIR}/python)
target_include_directories(kinrepair_python PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_link_libraries(kinrepair_python PRIVATE kinrepair nlohmann_json::nlohmann_json)
target_compile_options(kinrepair_python PRIVATE -Wall -Wextra)
# The type stubs (python/kinrepair.pyi, scripts/python-stubs.py) beside the module, where mypy and
# editors look for them.
add_custom_command(TARGET kinrepair_python POST_BUILD
  COMMAND ${CMAKE_COMMAND} -E copy_if_different ${CMAKE_CURRENT_SOURCE_DIR}/kinrepair.pyi ${PROJECT_BINARY_DIR}/python/kinrepair.pyi)
# The static library is linked into this shared object, so it must be position-independent code. Set on
# the library alone, not globally (CMAKE_POSITION_INDEPENDENT_CODE) and not as a second PIC copy of it
# (another full compile of src/): the CLI, tests and benchmarks stay non-PIC executables, and
# -fno-semantic-interposition keeps the library's inlining across its own functions, which -fPIC alone
# would give up for interposition a static library never sees. (`kinrepair repair` of CMU 01_01, three runs
# each at a load of 2.5: 2.02-2.21 s built so, 2.04-2.33 s without PIC.)
set_target_properties(kinrepair PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_compile_options(kinrepair PRIVATE -fno-semantic-interposition)

if(KINREPAIR_BUILD_TESTS)
  # python/tests with pytest on the real data, against the CLI's outputs; skipped (77) without pytest
  # or numpy for this Python. Whole real takes: *Slow (not run under the sanitizers, where it is not built).
  add_test(NAME PythonSlow.Pytest
    COMMAND ${CMAKE_COMMAND} -E env PYTHONPATH=${PROJECT_BINARY_DIR}/python PYTHONDONTWRITEBYTECODE=1
            KINREPAIR_CLI=$<TARGET_FILE:kinrepair-cli> KINREPAIR_DATA_DIR=${KINREPAIR_DATA_DIR}
            ${CMAKE_CURRENT_SOURCE_DIR}/tests/run_pytest.sh ${Python3_EXECUTABLE} ${CMAKE_CURRENT_SOURCE_DIR}/tests
            ${CMAKE_CURRENT_BINARY_DIR}/pytest-work)
  set_tests_properties(PythonSlow.Pytest PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
endif()
