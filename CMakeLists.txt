cmake_minimum_required(VERSION 3.18)
project(clrt VERSION 0.9.0 LANGUAGES CXX)
# Before any target: the install directories appear in the library's interface (a cache
# variable set only at the first configure would leave a fresh build's install without them).
include(GNUInstallDirs)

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
# xxHash (libxxhash-dev): the .clrt checksum, at memory speed.
pkg_check_modules(XXHASH REQUIRED IMPORTED_TARGET libxxhash)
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

# Every file of kernels/ is built into the library (src/trace/kernel_source.h): an installed
# clrt needs no kernel folder. Editing or adding a kernel file rewrites the generated source.
file(GLOB CLRT_KERNEL_FILES CONFIGURE_DEPENDS RELATIVE ${CMAKE_SOURCE_DIR}/kernels
  ${CMAKE_SOURCE_DIR}/kernels/*.cl ${CMAKE_SOURCE_DIR}/kernels/*.h)
list(TRANSFORM CLRT_KERNEL_FILES PREPEND ${CMAKE_SOURCE_DIR}/kernels/ OUTPUT_VARIABLE CLRT_KERNEL_PATHS)
string(REPLACE ";" "," CLRT_KERNEL_NAMES "${CLRT_KERNEL_FILES}")
set(CLRT_EMBEDDED_KERNELS ${CMAKE_BINARY_DIR}/generated/embedded_kernels.cpp)
add_custom_command(OUTPUT ${CLRT_EMBEDDED_KERNELS}
  COMMAND ${CMAKE_COMMAND} -DKERNEL_DIR=${CMAKE_SOURCE_DIR}/kernels -DNAMES=${CLRT_KERNEL_NAMES}
          -DOUTPUT=${CLRT_EMBEDDED_KERNELS} -P ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  DEPENDS ${CLRT_KERNEL_PATHS} ${CMAKE_SOURCE_DIR}/cmake/embed_kernels.cmake
  COMMENT "Building the kernel sources into the library"
  VERBATIM)

# What every part of the library compiles and links with.
add_library(clrt_config INTERFACE)
target_include_directories(clrt_config INTERFACE include src kernels ${CLHPP_INCLUDE})
target_compile_definitions(clrt_config INTERFACE
  CL_HPP_TARGET_OPENCL_VERSION=120 CL_HPP_MINIMUM_OPENCL_VERSION=120 CL_HPP_ENABLE_EXCEPTIONS)
target_link_libraries(clrt_config INTERFACE OpenCL::OpenCL nlohmann_json::nlohmann_json
  PkgConfig::TINYOBJ PkgConfig::STB PkgConfig::XXHASH Threads::Threads)
if(embree_FOUND)
  target_compile_definitions(clrt_config INTERFACE CLRT_HAVE_EMBREE=1)
  target_link_libraries(clrt_config INTERFACE embree)
endif()

# The public API's implementation (src/api, src/bench), compiled once for both libraries below.
file(GLOB CLRT_API_SOURCES CONFIGURE_DEPENDS src/api/*.cpp src/bench/*.cpp)
add_library(clrt_api_objects OBJECT ${CLRT_API_SOURCES})
set_target_properties(clrt_api_objects PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(clrt_api_objects PUBLIC clrt_config)
# Where the benchmark finds its meshes and scenes unless BenchOptions::assets_dir names a folder.
set_property(SOURCE src/bench/bench.cpp APPEND PROPERTY COMPILE_DEFINITIONS CLRT_ASSET_DIR="${CMAKE_SOURCE_DIR}/assets")

file(GLOB CLRT_LIB_SOURCES CONFIGURE_DEPENDS
  src/core/*.cpp src/scene/*.cpp src/bvh/*.cpp src/world/*.cpp src/trace/*.cpp src/render/*.cpp)
# clrt_internal: the internals. Position independent, so the shared library and the Python module
# can take its objects.
add_library(clrt_internal STATIC ${CLRT_LIB_SOURCES} ${CLRT_EMBEDDED_KERNELS})
set_target_properties(clrt_internal PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(clrt_internal PUBLIC clrt_config)
target_include_directories(clrt_internal PRIVATE ${TINYGLTF_INCLUDE})
# Every file that includes tiny_gltf.h must see the same configuration: no image writer, and
# external images left to clrt (read and checked as OBJ textures are).
target_compile_definitions(clrt_internal PRIVATE TINYGLTF_NO_STB_IMAGE_WRITE TINYGLTF_NO_EXTERNAL_IMAGE)
# clrt_lib: everything, for the tests (which reach the internals) and the Python module.
add_library(clrt_lib STATIC $<TARGET_OBJECTS:clrt_api_objects>)
set_target_properties(clrt_lib PROPERTIES POSITION_INDEPENDENT_CODE ON)
target_link_libraries(clrt_lib PUBLIC clrt_internal)

# libclrt.so: the public API (include/clrt/) and nothing else; every internal object is linked in
# (some public functions, such as the image writers, are defined there) and hidden by a version
# script, so a program built against the installed package needs only the public headers (the
# C++ standard library's) and this library.
add_library(clrt_shared SHARED $<TARGET_OBJECTS:clrt_api_objects>)
set_target_properties(clrt_shared PROPERTIES OUTPUT_NAME clrt EXPORT_NAME clrt VERSION ${PROJECT_VERSION}
  SOVERSION ${PROJECT_VERSION_MAJOR})
target_link_libraries(clrt_shared PRIVATE "$<LINK_LIBRARY:WHOLE_ARCHIVE,clrt_internal>")
target_include_directories(clrt_shared INTERFACE $<BUILD_INTERFACE:${CMAKE_SOURCE_DIR}/include>
  $<INSTALL_INTERFACE:${CMAKE_INSTALL_INCLUDEDIR}>)
target_link_options(clrt_shared PRIVATE "-Wl,--version-script=${CMAKE_SOURCE_DIR}/cmake/clrt.map")
if(NOT CLRT_SANITIZE)
  # Every symbol resolved at link time (a sanitizer build leaves its runtime's to the program).
  target_link_options(clrt_shared PRIVATE -Wl,--no-undefined)
endif()
set_property(TARGET clrt_shared APPEND PROPERTY LINK_DEPENDS ${CMAKE_SOURCE_DIR}/cmake/clrt.map)
add_library(clrt::clrt ALIAS clrt_shared)

file(GLOB CLRT_APP_SOURCES CONFIGURE_DEPENDS src/app/*.cpp)
add_executable(clrt ${CLRT_APP_SOURCES})
# The command line stands on the public API alone: it sees include/ (through clrt::clrt), CLI11
# and nlohmann's JSON (to print the benchmark's reports) and links libclrt.so, so an include
# from src/ or a call into the internals fails its build.
target_link_libraries(clrt PRIVATE clrt_shared CLI11::CLI11 nlohmann_json::nlohmann_json)
# A unity build: each of the command line's files instantiates CLI11's templates again; compiled
# together under ASan they take 38 s of CPU instead of 118 s (test.sh builds it twice).
set_target_properties(clrt PROPERTIES UNITY_BUILD ON INSTALL_RPATH "$ORIGIN/../${CMAKE_INSTALL_LIBDIR}")
# clrt view's window: GLFW 3.3 and OpenGL (libglfw3-dev, libgl-dev). Without them the command
# stays and says in one line that this build has no window.
find_package(glfw3 3.3 CONFIG QUIET)
find_package(OpenGL QUIET)
if(glfw3_FOUND AND OpenGL_FOUND)
  target_sources(clrt PRIVATE src/app/view/window.cpp)
  target_link_libraries(clrt PRIVATE glfw OpenGL::GL)
  set(CLRT_VIEW_BUILT ON)
  message(STATUS "clrt view: GLFW ${glfw3_VERSION} and OpenGL")
else()
  target_sources(clrt PRIVATE src/app/view/no_window.cpp)
  message(STATUS "clrt view: left out (no GLFW 3.3 or OpenGL: libglfw3-dev, libgl-dev)")
endif()

# The Python module (python/, issue #13 item 4): built on the public API when pybind11 and the
# Python 3 headers are found; it links clrt_lib's (position independent) objects.
option(CLRT_PYTHON "build the Python module clrt (python/; needs pybind11 and Python 3 headers)" ON)
add_subdirectory(python)

if(CLRT_FUZZ)
  add_executable(fuzz_inputs tests/fuzz/fuzz_inputs.cpp)
  target_link_libraries(fuzz_inputs PRIVATE clrt_lib -fsanitize=fuzzer)
endif()

# cmake --install build --prefix P: the clrt command, libclrt.so, the public headers and the
# package config, for find_package(clrt CONFIG REQUIRED) and clrt::clrt.
include(CMakePackageConfigHelpers)
install(TARGETS clrt RUNTIME DESTINATION ${CMAKE_INSTALL_BINDIR})
install(TARGETS clrt_shared EXPORT clrtTargets LIBRARY DESTINATION ${CMAKE_INSTALL_LIBDIR})
install(DIRECTORY include/clrt DESTINATION ${CMAKE_INSTALL_INCLUDEDIR})
install(EXPORT clrtTargets NAMESPACE clrt:: DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/clrt)
configure_package_config_file(cmake/clrtConfig.cmake.in ${CMAKE_BINARY_DIR}/clrtConfig.cmake
  INSTALL_DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/clrt)
write_basic_package_version_file(${CMAKE_BINARY_DIR}/clrtConfigVersion.cmake COMPATIBILITY SameMinorVersion)
install(FILES ${CMAKE_BINARY_DIR}/clrtConfig.cmake ${CMAKE_BINARY_DIR}/clrtConfigVersion.cmake
  DESTINATION ${CMAKE_INSTALL_LIBDIR}/cmake/clrt)

enable_testing()
add_subdirectory(tests)
