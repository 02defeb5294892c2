# One doctest executable per area; every test case is registered with ctest by name.
include(doctest)
set(CLRT_ASSET_DIR "${CMAKE_SOURCE_DIR}/assets")
file(GLOB CLRT_TEST_SOURCES CONFIGURE_DEPENDS test_*.cpp)
add_library(clrt_test_main STATIC test_main.cc oracle.cc)
target_link_libraries(clrt_test_main PUBLIC clrt_lib doctest::doctest)
target_compile_definitions(clrt_test_main PUBLIC
  CLRT_ASSET_DIR="${CLRT_ASSET_DIR}" CLRT_BINARY="$<TARGET_FILE:clrt>"
  CLRT_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
target_include_directories(clrt_test_main PUBLIC ${CMAKE_CURRENT_SOURCE_DIR})
foreach(src ${CLRT_TEST_SOURCES})
  get_filename_component(name ${src} NAME_WE)
  add_executable(${name} ${src})
  target_link_libraries(${name} PRIVATE clrt_test_main)
  add_dependencies(${name} clrt)
  doctest_discover_tests(${name} TEST_PREFIX "${name}: " PROPERTIES SKIP_RETURN_CODE 77)
endforeach()

# The kernels as a strict OpenCL C 1.2 compiler sees them (syntax only, warnings are errors),
# one run per kernel variant, so NVIDIA, AMD and Intel drivers will take them.
find_program(CLRT_CLANG NAMES clang-15 clang-14 clang)
# Each entry is file:defines; render.cl includes trace.cl and the shading headers.
foreach(entry "trace:" "trace:-DRT_SINGLE" "trace:-DRT_OCCLUSION" "trace:-DRT_SINGLE -DRT_OCCLUSION"
              "trace:-DRT_PLAIN_SLAB -DRT_PLAIN_TRIANGLE -DRT_OCCLUSION" "render:-DRT_OCCLUSION"
              "render:-DRT_SINGLE -DRT_NORMALS -DRT_TEXTURES -DRT_MIRROR -DRT_OCCLUSION")
  string(REPLACE ":" ";" parts "${entry}:")
  list(GET parts 0 file)
  list(GET parts 1 variant)
  string(REPLACE " " ";" variant_args "${variant}")
  string(MAKE_C_IDENTIFIER "${file}${variant}" test_name)
  if(CLRT_CLANG)
    add_test(NAME "opencl_c_1.2_syntax:${test_name}" COMMAND ${CLRT_CLANG} -x cl -cl-std=CL1.2 -fsyntax-only
      -Werror -Xclang -finclude-default-header -I ${CMAKE_SOURCE_DIR}/kernels ${variant_args}
      ${CMAKE_SOURCE_DIR}/kernels/${file}.cl)
  else()
    add_test(NAME "opencl_c_1.2_syntax:${test_name}" COMMAND ${CMAKE_COMMAND} -E echo "SKIPPED: no clang found")
    set_tests_properties("opencl_c_1.2_syntax:${test_name}" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
  endif()
endforeach()
if(CLRT_CLANG)
  add_test(NAME "opencl_c_1.2_syntax:probe" COMMAND ${CLRT_CLANG} -x cl -cl-std=CL1.2 -fsyntax-only -Werror
    -Xclang -finclude-default-header -I ${CMAKE_SOURCE_DIR}/kernels ${CMAKE_SOURCE_DIR}/kernels/probe.cl)
endif()
