# Run after a doctest executable is built (POST_BUILD, like doctest's own discovery): writes
# OUT, a ctest include file that gives the test cases of the doctest test suite "opencl"
# (those that may open an OpenCL device) the ctest label "opencl". The sanitizer stage of
# test.sh runs that label with leak checking off and everything else with it on.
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
  string(APPEND script "set_tests_properties([==[${PREFIX}${line}]==] PROPERTIES LABELS opencl)\n")
endforeach()
file(WRITE "${OUT}" "${script}")
