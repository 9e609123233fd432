# A program of one's own that uses the kinrepair library (docs/library.md). Either
#   cmake -S . -B build -DCMAKE_PREFIX_PATH=<where kinrepair was installed>    (find_package)
# or
#   cmake -S . -B build -DKINREPAIR_SOURCE_DIR=<a kinrepair checkout>           (add_subdirectory)
cmake_minimum_required(VERSION 3.20)
project(repair_take LANGUAGES CXX)

if(KINREPAIR_SOURCE_DIR)
  # Builds the library here as part of this project (its tests and benchmarks stay off).
  add_subdirectory(${KINREPAIR_SOURCE_DIR} kinrepair EXCLUDE_FROM_ALL)
else()
  find_package(kinrepair 0.1 REQUIRED)
endif()

add_executable(repair_take repair_take.cc)
target_link_libraries(repair_take PRIVATE kinrepair::kinrepair)
