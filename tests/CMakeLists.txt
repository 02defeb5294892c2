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
  doctest_discover_tests(${name} TEST_PREFIX "${name}: ")
endforeach()
