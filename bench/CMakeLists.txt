find_package(benchmark REQUIRED)
file(GLOB KINREPAIR_BENCH_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_bench.cc)
foreach(src ${KINREPAIR_BENCH_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE kinrepair benchmark::benchmark)
  target_compile_definitions(${name} PRIVATE KINREPAIR_DATA_DIR="${KINREPAIR_DATA_DIR}")
endforeach()

# Not a Google Benchmark: joint errors of the kinematic references on held-out takes (docs/accuracy.md).
add_executable(reference_accuracy reference_accuracy.cc)
target_link_libraries(reference_accuracy PRIVATE kinrepair CLI11::CLI11)
target_compile_definitions(reference_accuracy PRIVATE KINREPAIR_DATA_DIR="${KINREPAIR_DATA_DIR}")

# Not a benchmark either: where the repair's gap error comes from (docs/notes/repair-experiments.md).
add_executable(gap_diagnosis gap_diagnosis.cc)
target_link_libraries(gap_diagnosis PRIVATE kinrepair)
