# The Python module clrt (clrt_module.cpp), built on the public API only (include/clrt/).
# Debian's pybind11-dev and python3-numpy belong to /usr/bin/python3, which is used unless
# -DPython3_EXECUTABLE=... names another interpreter (an earlier python3 on PATH, e.g. pyenv's,
# would lack them).
set(CLRT_PYTHON_BUILT OFF PARENT_SCOPE)
if(NOT CLRT_PYTHON)
  message(STATUS "Python module: skipped (CLRT_PYTHON=OFF)")
  return()
endif()
if(CLRT_SANITIZE OR CLRT_FUZZ)
  # A sanitized module only loads into an interpreter started with the sanitizer runtime.
  message(STATUS "Python module: skipped in the sanitizer and fuzzer builds")
  return()
endif()
if(NOT DEFINED Python3_EXECUTABLE AND EXISTS /usr/bin/python3)
  set(Python3_EXECUTABLE /usr/bin/python3)
endif()
find_package(Python3 COMPONENTS Interpreter Development.Module)
if(NOT Python3_FOUND)
  message(STATUS "Python module: skipped (no Python 3 interpreter with its headers: python3-dev)")
  return()
endif()
find_package(pybind11 2.6 CONFIG QUIET)
if(NOT pybind11_FOUND)
  message(STATUS "Python module: skipped (pybind11 not found: pybind11-dev)")
  return()
endif()

# The source compiles as an object library that sees only include/, pybind11 and Python; the
# module then links it with clrt_lib (whose include paths reach the internals).
add_library(clrt_python_api OBJECT clrt_module.cpp)
target_include_directories(clrt_python_api PRIVATE ${CMAKE_SOURCE_DIR}/include)
target_link_libraries(clrt_python_api PRIVATE pybind11::module)
set_target_properties(clrt_python_api PROPERTIES POSITION_INDEPENDENT_CODE ON CXX_VISIBILITY_PRESET hidden
  VISIBILITY_INLINES_HIDDEN ON)
pybind11_add_module(clrt_python MODULE $<TARGET_OBJECTS:clrt_python_api>)
set_target_properties(clrt_python PROPERTIES OUTPUT_NAME clrt LIBRARY_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/python)
target_link_libraries(clrt_python PRIVATE clrt_lib)
message(STATUS "Python module: clrt for ${Python3_EXECUTABLE} (${Python3_VERSION}) in ${CMAKE_BINARY_DIR}/python")

# Installed where the interpreter looks under the install prefix: lib/python3.X/dist-packages
# on Debian (on sys.path for the prefixes /usr/local and /usr), lib/python3.X/site-packages
# elsewhere.
execute_process(COMMAND ${Python3_EXECUTABLE} -c
  "import sysconfig as s; p = s.get_path('platlib', 'posix_prefix', vars={'platbase': '', 'base': ''}).lstrip('/'); print(p.replace('site-packages', 'dist-packages') if 'deb_system' in s.get_scheme_names() else p)"
  OUTPUT_VARIABLE clrt_python_site OUTPUT_STRIP_TRAILING_WHITESPACE)
set(CLRT_PYTHON_INSTALL_DIR "${clrt_python_site}" CACHE STRING
  "where cmake --install puts the Python module, relative to the install prefix")
install(TARGETS clrt_python LIBRARY DESTINATION ${CLRT_PYTHON_INSTALL_DIR} COMPONENT python)

# For tests/CMakeLists.txt: the interpreter, and whether it can run the tests.
execute_process(COMMAND ${Python3_EXECUTABLE} -c "import numpy, pytest" RESULT_VARIABLE clrt_python_test_status
  OUTPUT_QUIET ERROR_QUIET)
set(CLRT_PYTHON_BUILT ON PARENT_SCOPE)
set(CLRT_PYTHON_EXECUTABLE ${Python3_EXECUTABLE} PARENT_SCOPE)
if(clrt_python_test_status EQUAL 0)
  set(CLRT_PYTHON_TESTABLE ON PARENT_SCOPE)
else()
  set(CLRT_PYTHON_TESTABLE OFF PARENT_SCOPE)
  message(STATUS "Python module: its tests will be skipped (${Python3_EXECUTABLE} lacks numpy or pytest: "
                 "python3-numpy, python3-pytest)")
endif()
