cmake_minimum_required(VERSION 3.20)
project(kinrepair VERSION 0.1.0 LANGUAGES CXX)

set(CMAKE_CXX_STANDARD 20)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
# Built on its own (not through a parent's add_subdirectory): Release by default, tests and benchmarks on.
if(CMAKE_SOURCE_DIR STREQUAL PROJECT_SOURCE_DIR)
  set(KINREPAIR_TOP_LEVEL ON)
else()
  set(KINREPAIR_TOP_LEVEL OFF)
endif()
if(KINREPAIR_TOP_LEVEL AND NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

# Tests and benchmarks need GoogleTest and Google Benchmark; the quick start turns both off
# (scripts/quickstart.sh), scripts/test.sh turns both on.
option(KINREPAIR_BUILD_TESTS "Build the GoogleTest suite" ${KINREPAIR_TOP_LEVEL})
option(KINREPAIR_BUILD_BENCH "Build the Google Benchmark programs" ${KINREPAIR_TOP_LEVEL})
option(KINREPAIR_INSTALL "Install the library, its headers, the CLI and the CMake package (cmake --install)"
       ${KINREPAIR_TOP_LEVEL})
option(KINREPAIR_BUILD_FUZZERS "Build libFuzzer targets (needs clang)" OFF)
option(KINREPAIR_SANITIZE "Build everything with AddressSanitizer + UndefinedBehaviorSanitizer" OFF)
option(KINREPAIR_BUILD_PYTHON "Build the Python module kinrepair when pybind11 and Python's headers are found (python/)"
       ${KINREPAIR_TOP_LEVEL})
option(KINREPAIR_UNITY_LIBRARY "Compile the library as a unity build (faster clean builds; CI)" OFF)
option(KINREPAIR_BUILD_TRAINER "Build the neural trainer kinrepair-train (needs LibTorch; tools/train)" OFF)
# The one setting through which tests and benchmarks find the shared real data.
set(KINREPAIR_DATA_DIR "${PROJECT_SOURCE_DIR}/../shared/data" CACHE PATH
    "Folder with the real mocap data (see ../shared/data/SOURCES.md)")

if(KINREPAIR_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(KINREPAIR_BUILD_FUZZERS)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

include(GNUInstallDirs)

find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(nlohmann_json 3.2 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(fmt REQUIRED)
find_package(Threads REQUIRED)
find_package(TBB REQUIRED)
# glTF export (src/io/gltf.cc): Debian's libtinygltf-dev, a shared library with the container code.
find_package(TinyGLTF REQUIRED)
# XXH3 hashes of a batch's inputs and outputs (src/batch/hash.cc): libxxhash-dev's header, used inline
# (XXH_INLINE_ALL), so nothing is linked and the installed package needs nothing more.
find_path(KINREPAIR_XXHASH_INCLUDE_DIR xxhash.h)
if(NOT KINREPAIR_XXHASH_INCLUDE_DIR)
  message(FATAL_ERROR "xxhash.h not found: install libxxhash-dev (scripts/install-deps.sh --demo)")
endif()

# The library: every .cc under src/ (one folder per module, see README "Architecture").
file(GLOB_RECURSE KINREPAIR_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/src/*.cc)
# Built-in templates: templates/*.json compiled in (re-generated when a template changes).
file(GLOB KINREPAIR_TEMPLATE_FILES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/templates/*.json)
set(KINREPAIR_TEMPLATES_CC ${PROJECT_BINARY_DIR}/generated/builtin_templates.cc)
add_custom_command(
  OUTPUT ${KINREPAIR_TEMPLATES_CC}
  COMMAND ${CMAKE_COMMAND} -DSOURCE_DIR=${PROJECT_SOURCE_DIR} -DOUTPUT=${KINREPAIR_TEMPLATES_CC}
          -P ${PROJECT_SOURCE_DIR}/cmake/embed_templates.cmake
  DEPENDS ${KINREPAIR_TEMPLATE_FILES} ${PROJECT_SOURCE_DIR}/cmake/embed_templates.cmake
  COMMENT "Embedding marker-set templates")
add_library(kinrepair STATIC ${KINREPAIR_SOURCES} ${KINREPAIR_TEMPLATES_CC})
# The library as a unity build (batches of 16 sources): Eigen's and Ceres' headers are compiled once
# per batch instead of once per file (the sanitizer build's library: 488 -> 313 s of CPU).
# scripts/test.sh turns it on for its sanitizer build only: the release build, whose outputs the docs
# quote, is compiled file by file as a developer's is (batched, two files' same-named helpers could
# meet as overloads rather than clash). The sources whose file-local helpers share a name with another
# file's are kept out of the batches (a new clash shows up as a "redefinition" error).
if(KINREPAIR_UNITY_LIBRARY)
  set_target_properties(kinrepair PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 16)
endif()
set_source_files_properties(
  ${PROJECT_SOURCE_DIR}/src/calibrate/from_motion.cc ${PROJECT_SOURCE_DIR}/src/io/bvh.cc
  ${PROJECT_SOURCE_DIR}/src/neural/training_data.cc ${PROJECT_SOURCE_DIR}/src/repair/evidence.cc
  ${PROJECT_SOURCE_DIR}/src/io/c3d_write.cc
  PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
add_library(kinrepair::kinrepair ALIAS kinrepair)  # the same name as the installed package's target
target_include_directories(kinrepair
  PUBLIC $<BUILD_INTERFACE:${PROJECT_SOURCE_DIR}/include> $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>
  PRIVATE ${PROJECT_SOURCE_DIR}/src ${KINREPAIR_XXHASH_INCLUDE_DIR})
target_compile_features(kinrepair PUBLIC cxx_std_20)
# nlohmann_json is the library's own business (no public header includes it): header-only, so nothing
# of it is linked or exported, and a program using the package needs no JSON library.
target_link_libraries(kinrepair PUBLIC Eigen3::Eigen fmt::fmt Threads::Threads
  PRIVATE TBB::tbb TinyGLTF::TinyGLTF $<BUILD_INTERFACE:nlohmann_json::nlohmann_json>)
target_compile_options(kinrepair PRIVATE -Wall -Wextra -Wpedantic)
target_compile_definitions(kinrepair PUBLIC KINREPAIR_VERSION="${PROJECT_VERSION}")
# Where load_default_model finds the shipped neural models (src/neural/model.cc only).
set_source_files_properties(${PROJECT_SOURCE_DIR}/src/neural/model.cc PROPERTIES
  COMPILE_DEFINITIONS KINREPAIR_MODEL_DIR="${PROJECT_SOURCE_DIR}/models")

# HTML report page: web/ bundled by npm/esbuild (or the committed web/dist/report.js) compiled in.
include(cmake/web_bundle.cmake)
target_sources(kinrepair PRIVATE ${KINREPAIR_WEB_BUNDLE_CC})

# The command-line tool.
file(GLOB KINREPAIR_APP_SOURCES CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/apps/kinrepair/*.cc)
add_executable(kinrepair-cli ${KINREPAIR_APP_SOURCES})
# Unity build in two batches: each cmd_*.cc is light, but each compiled CLI11's header-only code on its
# own (about 8 s a file at -O3); batched, the CLI compiles in about a fifth of the CPU time (the quick
# start's build). A name clash between two files' anonymous namespaces shows up here as an error.
set_target_properties(kinrepair-cli PROPERTIES OUTPUT_NAME kinrepair UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 8)
target_link_libraries(kinrepair-cli PRIVATE kinrepair CLI11::CLI11 nlohmann_json::nlohmann_json)
# The CLI is built with the library, never against the installed package: like the tests it may use the
# library's internal headers (src/core/json_text.h, how its JSON outputs are written).
target_include_directories(kinrepair-cli PRIVATE ${PROJECT_SOURCE_DIR}/src)
target_compile_options(kinrepair-cli PRIVATE -Wall -Wextra)

# Writes the templates derived from cmu41 (templates/README.md); a developer tool, not installed.
add_executable(kinrepair-make-templates tools/templates/make_templates.cc)
target_link_libraries(kinrepair-make-templates PRIVATE kinrepair)
target_compile_options(kinrepair-make-templates PRIVATE -Wall -Wextra)

if(KINREPAIR_INSTALL)
  include(cmake/install.cmake)
endif()

if(KINREPAIR_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
if(KINREPAIR_BUILD_BENCH)
  add_subdirectory(bench)
endif()
if(KINREPAIR_BUILD_FUZZERS)
  add_subdirectory(fuzz)
endif()
if(KINREPAIR_BUILD_TRAINER)
  add_subdirectory(tools/train)
endif()
# The Python module (python/, docs/python.md), after enable_testing() so that its pytest test is seen.
# Not with the sanitizers or fuzzers: python would need their runtimes preloaded, and the module adds
# no parser coverage there.
if(KINREPAIR_BUILD_PYTHON)
  if(KINREPAIR_SANITIZE OR KINREPAIR_BUILD_FUZZERS)
    message(STATUS "kinrepair Python module: skipped (not built with the sanitizers or fuzzers)")
  else()
    find_package(Python3 3.8 QUIET COMPONENTS Interpreter Development.Module)
    if(Python3_FOUND)
      set(PYBIND11_FINDPYTHON ON)  # the Python3 found above, not pybind11's own search
      find_package(pybind11 2.6 CONFIG QUIET)
    endif()
    if(Python3_FOUND AND pybind11_FOUND)
      add_subdirectory(python)
    else()
      message(STATUS "kinrepair Python module: skipped (needs pybind11-dev and python3-dev)")
    endif()
  endif()
endif()
