# Browser test of the HTML report: report_browser_test.mjs makes reports with the CLI (a real take
# and a 20,000-frame x 100-marker one), opens them in headless Debian chromium through
# playwright-core (web/node_modules, `cd web && npm ci`) and checks them. Exit 77 (skipped) when
# node, chromium or playwright-core is missing. Named *Slow: not run under the sanitizers.
add_executable(report_fixture report_fixture.cc)
target_link_libraries(report_fixture PRIVATE kinrepair nlohmann_json::nlohmann_json)
target_compile_options(report_fixture PRIVATE -Wall -Wextra)

find_program(KINREPAIR_NODE_FOR_TESTS NAMES node nodejs)
if(KINREPAIR_NODE_FOR_TESTS)
  set(browser_test_command ${KINREPAIR_NODE_FOR_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/report_browser_test.mjs
      --cli $<TARGET_FILE:kinrepair-cli> --fixture $<TARGET_FILE:report_fixture>
      --work ${CMAKE_CURRENT_BINARY_DIR}/work --data ${KINREPAIR_DATA_DIR})
else()
  set(browser_test_command sh -c "echo 'node not found: browser test skipped'; exit 77")
endif()
add_test(NAME BrowserReportSlow.Chromium COMMAND ${browser_test_command})
set_tests_properties(BrowserReportSlow.Chromium PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 RUN_SERIAL TRUE)

# glTF viewer test: the .glb files of tests/gltf/make_cases.sh through the Khronos validator (npm
# gltf-validator) and three.js's GLTFLoader in headless chromium, joint positions against forward
# kinematics (gltf_browser_test.mjs). Exit 77 (skipped) when node, chromium or web/node_modules is missing.
if(KINREPAIR_NODE_FOR_TESTS)
  set(gltf_test_command ${KINREPAIR_NODE_FOR_TESTS} ${CMAKE_CURRENT_SOURCE_DIR}/gltf_browser_test.mjs
      --cli $<TARGET_FILE:kinrepair-cli> --expected $<TARGET_FILE:gltf_expected>
      --work ${CMAKE_CURRENT_BINARY_DIR}/gltf --data ${KINREPAIR_DATA_DIR})
else()
  set(gltf_test_command sh -c "echo 'node not found: glTF browser test skipped'; exit 77")
endif()
add_test(NAME BrowserGltfSlow.ValidatorAndThreeJs COMMAND ${gltf_test_command})
set_tests_properties(BrowserGltfSlow.ValidatorAndThreeJs PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 RUN_SERIAL TRUE)
