# The HTML report's front end (web/, see docs/report.md). web/dist/report.js is committed: when
# node and web/node_modules (cd web && npm ci) are present it is rebuilt whenever a web source is
# newer; otherwise the committed bundle is used as it is, so every machine builds the same report.
# Defines KINREPAIR_WEB_BUNDLE_CC, the generated C++ source that holds the bundle.
set(KINREPAIR_WEB_DIR ${PROJECT_SOURCE_DIR}/web)
set(KINREPAIR_WEB_BUNDLE ${KINREPAIR_WEB_DIR}/dist/report.js)
file(GLOB KINREPAIR_WEB_SOURCES CONFIGURE_DEPENDS ${KINREPAIR_WEB_DIR}/src/*.js ${KINREPAIR_WEB_DIR}/src/*.css)
find_program(KINREPAIR_NODE NAMES node nodejs)
if(KINREPAIR_NODE AND EXISTS ${KINREPAIR_WEB_DIR}/node_modules/esbuild/package.json
   AND EXISTS ${KINREPAIR_WEB_DIR}/node_modules/three/package.json)
  message(STATUS "Report page: rebuilt from web/ with ${KINREPAIR_NODE} when its sources change")
  add_custom_command(
    OUTPUT ${KINREPAIR_WEB_BUNDLE}
    COMMAND ${KINREPAIR_NODE} ${KINREPAIR_WEB_DIR}/build.mjs
    WORKING_DIRECTORY ${KINREPAIR_WEB_DIR}
    DEPENDS ${KINREPAIR_WEB_SOURCES} ${KINREPAIR_WEB_DIR}/build.mjs ${KINREPAIR_WEB_DIR}/package-lock.json
    COMMENT "Bundling the report page (web/src + three.js -> web/dist/report.js)")
else()
  message(STATUS "Report page: node or web/node_modules not found, using the committed web/dist/report.js "
                 "(to rebuild it from web/src: cd web && npm ci)")
endif()
if(NOT EXISTS ${KINREPAIR_WEB_BUNDLE})
  message(FATAL_ERROR "web/dist/report.js is missing: restore it from git or build it (cd web && npm ci && npm run build)")
endif()
set(KINREPAIR_WEB_BUNDLE_CC ${PROJECT_BINARY_DIR}/generated/web_bundle.cc)
add_custom_command(
  OUTPUT ${KINREPAIR_WEB_BUNDLE_CC}
  COMMAND ${CMAKE_COMMAND} -DINPUT=${KINREPAIR_WEB_BUNDLE} -DOUTPUT=${KINREPAIR_WEB_BUNDLE_CC}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_web.cmake
  DEPENDS ${KINREPAIR_WEB_BUNDLE} ${PROJECT_SOURCE_DIR}/cmake/embed_web.cmake
  COMMENT "Embedding the report page script")
