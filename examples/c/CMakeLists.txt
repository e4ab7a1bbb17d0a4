# The C example hosts built against an installed isocast:
#   cmake -S examples/c -B build -DCMAKE_PREFIX_PATH=PREFIX && cmake --build build
cmake_minimum_required(VERSION 3.21)
project(isocast_c_examples C)
set(CMAKE_C_STANDARD 11)
find_package(isocast 0.1 REQUIRED)
foreach(example render bad_input)
  add_executable(${example} ${example}.c)
  target_link_libraries(${example} PRIVATE isocast::isocast m)
endforeach()
