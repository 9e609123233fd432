# Blender's own BVH importer on the BVH kinrepair writes for a CMU skeleton (whose clavicles and
# fingers have 1 or 2 rotation degrees of freedom; Blender takes only 0 or 3 rotation channels).
# Exit 77 (skipped) when blender is not installed: it is not among the test dependencies (about 150
# Debian packages); `apt-get install --no-install-recommends blender` runs it. Named *Slow.
add_test(NAME BlenderSlow.ImportsTheBvhOfACmuSkeleton
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/bvh_import_test.sh $<TARGET_FILE:kinrepair-cli> ${KINREPAIR_DATA_DIR}
                 ${CMAKE_CURRENT_BINARY_DIR}/work)
set_tests_properties(BlenderSlow.ImportsTheBvhOfACmuSkeleton PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300)
# Blender's BVH and glTF importers on every BVH and .glb of tests/gltf/make_cases.sh (the CMU, HDM05 and
# automatic subjects): joint positions at three frames within 0.1 mm of the project's forward kinematics.
add_test(NAME BlenderSlow.JointsOfBvhAndGltfMatchForwardKinematics
         COMMAND sh ${CMAKE_CURRENT_SOURCE_DIR}/joints_test.sh $<TARGET_FILE:kinrepair-cli> $<TARGET_FILE:gltf_expected>
                 ${KINREPAIR_DATA_DIR} ${CMAKE_CURRENT_BINARY_DIR}/joints)
set_tests_properties(BlenderSlow.JointsOfBvhAndGltfMatchForwardKinematics PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600)
