# kinrepair-train: the neural solver's trainer (LibTorch). Only with -DKINREPAIR_BUILD_TRAINER=ON.
find_package(Torch QUIET)
if(NOT Torch_FOUND)
  message(WARNING "KINREPAIR_BUILD_TRAINER is ON but LibTorch was not found (Debian: apt-get install libtorch-dev); "
                  "kinrepair-train is not built")
  return()
endif()
add_executable(kinrepair-train train.cc)
target_link_libraries(kinrepair-train PRIVATE kinrepair CLI11::CLI11 ${TORCH_LIBRARIES})
target_compile_options(kinrepair-train PRIVATE -Wall -Wextra)
