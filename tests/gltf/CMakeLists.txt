# glTF viewer tests: the .glb files of convert, solve and repair (made by make_cases.sh) checked by the
# Khronos validator and three.js's GLTFLoader in chromium (viewers_test.mjs, tests/browser's setup), and
# imported by Blender (blender_gltf_test.sh, where Blender is installed). gltf_expected computes, without
# the glTF writer, where a viewer must show the joints.
add_executable(gltf_expected gltf_expected.cc)
target_link_libraries(gltf_expected PRIVATE kinrepair nlohmann_json::nlohmann_json)
target_compile_options(gltf_expected PRIVATE -Wall -Wextra)
