cmake_minimum_required(VERSION 3.18)
project(clrt LANGUAGES CXX)

if(NOT CMAKE_BUILD_TYPE)
  set(CMAKE_BUILD_TYPE Release)
endif()
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)

option(CLRT_SANITIZE "build with AddressSanitizer and UndefinedBehaviorSanitizer" OFF)
option(CLRT_FUZZ "also build the libFuzzer target (clang only)" OFF)
# The host tracer's SIMD (kernels/rt_simd.h) is 8 lanes wide: with the build machine's vector
# units (AVX2 and up) each is one instruction, without them the compiler splits it in two SSE
# halves. Off for a portable binary.
option(CLRT_NATIVE "compile for the build machine's CPU (-march=native)" ON)

find_package(Threads REQUIRED)
find_package(OpenCL REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(CLI11 REQUIRED)
find_package(doctest REQUIRED)
find_package(PkgConfig REQUIRED)
pkg_check_modules(TINYOBJ REQUIRED IMPORTED_TARGET tinyobjloader)
pkg_check_modules(STB REQUIRED IMPORTED_TARGET stb)
find_path(CLHPP_INCLUDE CL/opencl.hpp REQUIRED)
# Debian's libtinygltf-dev: the header is compiled into clrt (src/scene/tiny_gltf.cpp), so the
# sanitizer and fuzzer builds instrument it too.
find_path(TINYGLTF_INCLUDE tiny_gltf.h REQUIRED)
find_package(embree 3 QUIET)

# Floating-point contraction off everywhere: the host tracer must do exactly the kernels'
# arithmetic (the kernels build with FP_CONTRACT OFF), and the slab test relies on IEEE
# infinities, so never fast-math.
add_compile_options(-Wall -Wextra -ffp-contract=off -fno-fast-math)
if(CLRT_NATIVE)
  add_compile_options(-march=native)
endif()
if(CLRT_SANITIZE)
  add_compile_options(-fsanitize=address,undefined -fno-omit-frame-pointer -fno-sanitize-recover=undefined)
  add_link_options(-fsanitize=address,undefined)
endif()
if(CLRT_FUZZ)
  add_compile_options(-fsanitize=fuzzer-no-link)
endif()

file(GLOB CLRT_LIB_SOURCES CONFIGURE_DEPENDS
  src/api/*.cpp src/core/*.cpp src/scene/*.cpp src/bvh/*.cpp src/trace/*.cpp src/render/*.cpp)
add_library(clrt_lib STATIC ${CLRT_LIB_SOURCES})
target_include_directories(clrt_lib PUBLIC include src kernels ${CLHPP_INCLUDE})
target_include_directories(clrt_lib PRIVATE ${TINYGLTF_INCLUDE})
# Every file that includes tiny_gltf.h must see the same configuration: no image writer, and
# external images left to clrt (read and checked as OBJ textures are).
target_compile_definitions(clrt_lib PRIVATE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
target_compile_definitions(clrt_lib PUBLIC
  CLRT_KERNEL_DIR="${CMAKE_SOURCE_DIR}/kernels"
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
target_link_libraries(clrt_lib PUBLIC OpenCL::OpenCL nlohmann_json::nlohmann_json
  PkgConfig::TINYOBJ PkgConfig::STB Threads::Threads)
if(embree_FOUND)
  target_compile_definitions(clrt_lib PUBLIC CLRT_HAVE_EMBREE=1)
  target_link_libraries(clrt_lib PUBLIC embree)
endif()

file(GLOB CLRT_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
add_executable(clrt ${CLRT_APP_SOURCES})
target_link_libraries(clrt PRIVATE clrt_lib CLI11::CLI11)

# The Python module (python/, issue #13 item 4): built on the public API when pybind11 and the
# Python 3 headers are found. It links clrt_lib's objects into a shared module, so they must be
# position independent.
option(CLRT_PYTHON "build the Python module clrt (python/; needs pybind11 and Python 3 headers)" ON)
set_target_properties(clrt_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
add_subdirectory(python)

if(CLRT_FUZZ)
  add_executable(fuzz_inputs tests/fuzz/fuzz_inputs.cpp)
  target_link_libraries(fuzz_inputs PRIVATE clrt_lib -fsanitize=fuzzer)
endif()

enable_testing()
add_subdirectory(tests)
