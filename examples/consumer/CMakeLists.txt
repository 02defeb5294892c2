# A program that uses clrt as an installed package: configure with
#   cmake -S examples/consumer -B B -DCMAKE_PREFIX_PATH=<clrt install prefix>
# tests/check_install.sh builds it against a staged install and runs it. With
# -DCLRT_README_EXAMPLE=file it also builds that file (the README's example) as readme_example.
cmake_minimum_required(VERSION 3.18)
project(clrt_consumer LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)

find_package(clrt CONFIG REQUIRED)

add_executable(consumer main.cpp)
target_link_libraries(consumer PRIVATE clrt::clrt)
add_executable(trace_rays trace_rays.cpp)
target_link_libraries(trace_rays PRIVATE clrt::clrt)

if(CLRT_README_EXAMPLE)
  add_executable(readme_example ${CLRT_README_EXAMPLE})
  target_link_libraries(readme_example PRIVATE clrt::clrt)
endif()
