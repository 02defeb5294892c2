# Run after a doctest executable is built (POST_BUILD, like doctest's own discovery): writes
# OUT, a ctest include file that gives the test cases of the doctest test suite "opencl"
# (those that may open an OpenCL device) the ctest label "opencl" and the fixture kernel_cache
# (tests/warm_kernel_cache.sh), which fills the kernel caches before them. The sanitizer stage of
# test.sh runs that label with leak checking off and everything else with it on.
# ctest's discovery splits a test case name at ';' (a CMake list separator) into tests that
# match nothing and pass with no assertion: such names are refused here.
execute_process(COMMAND "${EXE}" --list-test-cases --no-version=true OUTPUT_VARIABLE all_cases RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "${EXE} --list-test-cases failed (${status})")
endif()
string(FIND "${all_cases}" ";" semicolon)
if(NOT semicolon EQUAL -1)
  message(FATAL_ERROR "${EXE}: a test case name holds ';', which ctest would split into tests that run nothing")
endif()
execute_process(COMMAND "${EXE}" --list-test-cases --test-suite=opencl --no-version=true
                OUTPUT_VARIABLE listing RESULT_VARIABLE status)
if(NOT status EQUAL 0)
  message(FATAL_ERROR "${EXE} --list-test-cases failed (${status})")
endif()
string(REPLACE "\n" ";" lines "${listing}")
set(script "")
foreach(line IN LISTS lines)
  if(line STREQUAL "" OR line MATCHES "^\\[doctest\\]" OR line MATCHES "^=+$")
    continue()
  endif()
  string(APPEND script
         "set_tests_properties([==[${PREFIX}${line}]==] PROPERTIES LABELS opencl FIXTURES_REQUIRED kernel_cache)\n")
endforeach()
file(WRITE "${OUT}" "${script}")
