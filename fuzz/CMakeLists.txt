# libFuzzer targets, one per parser: fuzz/<name>_fuzz.cc -> <name>_fuzz.
file(GLOB KINREPAIR_FUZZ_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*_fuzz.cc)
foreach(src ${KINREPAIR_FUZZ_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE kinrepair)
  target_link_options(${name} PRIVATE -fsanitize=fuzzer)
endforeach()
