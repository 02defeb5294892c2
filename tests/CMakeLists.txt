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
  # The cases in the doctest suite "opencl" get the ctest label "opencl" (tests/doctest_labels.cmake).
  set(labels_file ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels.cmake)
  add_custom_command(TARGET ${name} POST_BUILD BYPRODUCTS ${labels_file}
    COMMAND ${CMAKE_COMMAND} -D EXE=$<TARGET_FILE:${name}> "-DPREFIX=${name}: " -D OUT=${labels_file}
            -P ${CMAKE_CURRENT_SOURCE_DIR}/doctest_labels.cmake VERBATIM)
  set(labels_stub ${CMAKE_CURRENT_BINARY_DIR}/${name}_labels_include.cmake)
  file(WRITE ${labels_stub} "if(EXISTS [==[${labels_file}]==])\n  include([==[${labels_file}]==])\nendif()\n")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${labels_stub})
endforeach()

# The fixture "kernel_cache" (tests/warm_kernel_cache.sh): the kernel variants the device suites
# use, built once before them; every test with the label opencl requires it (doctest_labels.cmake
# for the doctest cases).
add_test(NAME "opencl:kernel_cache" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/warm_kernel_cache.sh
  $<TARGET_FILE:clrt> ${CLRT_ASSET_DIR})
set_tests_properties("opencl:kernel_cache" PROPERTIES FIXTURES_SETUP kernel_cache LABELS opencl TIMEOUT 600)

# The scheduler recipes of a split render (scripts/), checked where a Debian tool can: the
# shell scripts with bash -n, the Slurm script for its array task id, the Kubernetes manifests
# with python3-yaml (an Indexed Job whose completions match clrt_task.sh count).
set(clrt_scripts ${CMAKE_SOURCE_DIR}/scripts)
add_test(NAME "recipes:shell_scripts" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_recipes.sh ${clrt_scripts})
add_test(NAME "recipes:k8s_indexed_job" COMMAND python3 ${CMAKE_CURRENT_SOURCE_DIR}/check_k8s_job.py
  ${clrt_scripts}/k8s_render_job.yaml ${clrt_scripts}/k8s_stitch_job.yaml ${clrt_scripts}/clrt_task.sh)
# docs/split-renders.md's Slurm recipe on a real one-node Slurm started by the test (tests/check_slurm.sh:
# munged, slurmctld and slurmd on loopback, all in a temporary folder), its stitched frames
# against one process's render. A skip where the daemons cannot start (not root, no slurm-wlm).
if(NOT CLRT_SANITIZE)
  add_test(NAME "recipes:slurm_cluster" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_slurm.sh
    $<TARGET_FILE:clrt> ${CMAKE_SOURCE_DIR})
  set_tests_properties("recipes:slurm_cluster" PROPERTIES TIMEOUT 300 SKIP_RETURN_CODE 77 LABELS opencl)
endif()

# The kernels as a strict OpenCL C 1.2 compiler sees them (syntax only, warnings are errors),
# one run per kernel variant, so NVIDIA, AMD and Intel drivers will take them.
find_program(CLRT_CLANG NAMES clang-15 clang-14 clang)
# The built-in kernels' include expansion is checked against clang's preprocessor.
if(CLRT_CLANG)
  target_compile_definitions(test_kernel_source PRIVATE CLRT_CLANG="${CLRT_CLANG}")
endif()
# Each entry is file:defines; render.cl includes trace.cl and the shading headers.
foreach(entry "trace:" "trace:-DRT_SINGLE" "trace:-DRT_OCCLUSION" "trace:-DRT_SINGLE -DRT_OCCLUSION"
              "trace:-DRT_PLAIN_SLAB -DRT_PLAIN_TRIANGLE -DRT_OCCLUSION" "render:-DRT_OCCLUSION"
              "render:-DRT_SINGLE -DRT_NORMALS -DRT_TEXTURES -DRT_MIRROR -DRT_OCCLUSION"
              "trace:-DRT_WIDE -DRT_OCCLUSION" "trace:-DRT_WIDE -DRT_SINGLE"
              "trace:-DRT_WIDE -DRT_QUANT -DRT_OCCLUSION" "trace:-DRT_WIDE -DRT_QUANT -DRT_SINGLE -DRT_PLAIN_SLAB"
              "render:-DRT_WIDE -DRT_NORMALS -DRT_TEXTURES -DRT_MIRROR -DRT_OCCLUSION"
              "render:-DRT_WIDE -DRT_QUANT -DRT_SINGLE -DRT_OCCLUSION"
              "trace:-DRT_MASKS -DRT_ALL -DRT_OCCLUSION" "trace:-DRT_MASKS -DRT_ALL -DRT_SINGLE"
              "trace:-DRT_WIDE -DRT_PACKETS -DRT_MASKS -DRT_ALL -DRT_OCCLUSION"
              "trace:-DRT_WIDE -DRT_GPU -DRT_MASKS -DRT_ALL -DRT_OCCLUSION"
              "trace:-DRT_WIDE -DRT_QUANT -DRT_ALL -DRT_SINGLE" "render:-DRT_WIDE -DRT_MASKS -DRT_OCCLUSION")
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

# Kernel memory safety: the clrt binary under Oclgrind on tiny scenes (tests/oclgrind/check.sh).
# One fixture writes the scenes and probes the device and the --layout options, then each case
# of the script is a test. Not in the sanitizer build: ASan must be the first library loaded,
# and Oclgrind's runtime is preloaded. The shim only needs the OpenCL headers; it must not
# pull in the ICD loader.
if(NOT CLRT_SANITIZE)
  add_library(clrt_oclgrind_fill MODULE oclgrind/fill_as_write.cpp)
  target_include_directories(clrt_oclgrind_fill PRIVATE $<TARGET_PROPERTY:OpenCL::OpenCL,INTERFACE_INCLUDE_DIRECTORIES>)
  set(oclgrind_check ${CMAKE_CURRENT_SOURCE_DIR}/oclgrind/check.sh)
  set_property(DIRECTORY APPEND PROPERTY CMAKE_CONFIGURE_DEPENDS ${oclgrind_check})
  execute_process(COMMAND bash ${oclgrind_check} - - list OUTPUT_VARIABLE oclgrind_cases
                  RESULT_VARIABLE oclgrind_list_status OUTPUT_STRIP_TRAILING_WHITESPACE)
  if(NOT oclgrind_list_status EQUAL 0 OR oclgrind_cases STREQUAL "")
    message(FATAL_ERROR "tests/oclgrind/check.sh list failed (${oclgrind_list_status})")
  endif()
  string(REPLACE "\n" ";" oclgrind_cases "${oclgrind_cases}")
  set(oclgrind_work ${CMAKE_CURRENT_BINARY_DIR}/oclgrind)
  foreach(case setup ${oclgrind_cases})
    add_test(NAME "oclgrind:${case}" COMMAND bash ${oclgrind_check} $<TARGET_FILE:clrt> ${oclgrind_work} ${case})
    set_tests_properties("oclgrind:${case}" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 600 LABELS opencl
      ENVIRONMENT "OCLGRIND_FILL_SHIM=$<TARGET_FILE:clrt_oclgrind_fill>")
  endforeach()
  set_tests_properties("oclgrind:setup" PROPERTIES FIXTURES_SETUP oclgrind_scenes)
  foreach(case ${oclgrind_cases})
    set_tests_properties("oclgrind:${case}" PROPERTIES FIXTURES_REQUIRED oclgrind_scenes)
  endforeach()
endif()

# clrt view in a real window (tests/check_view.sh): Xvfb and xdotool from Debian (scripts/setup.sh
# installs them). Each case runs the command, which lists the OpenCL devices: label opencl.
if(CLRT_VIEW_BUILT AND NOT CLRT_SANITIZE)
  find_program(CLRT_XVFB_RUN xvfb-run)
  find_program(CLRT_XDOTOOL xdotool)
  if(CLRT_XVFB_RUN AND CLRT_XDOTOOL)
    foreach(case open progressive xkey runner animated fallback refusals)
      add_test(NAME "view:${case}" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_view.sh $<TARGET_FILE:clrt>
        ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/view_${case} ${case})
      set_tests_properties("view:${case}" PROPERTIES SKIP_RETURN_CODE 77 TIMEOUT 300 LABELS opencl)
    endforeach()
  else()
    message(FATAL_ERROR "clrt view is built but xvfb-run or xdotool is missing for its tests: scripts/setup.sh installs them")
  endif()
endif()

# The installed package as a user meets it (tests/check_install.sh): cmake --install into a
# staging prefix, examples/consumer and the README's C++ example built against it with
# find_package(clrt) and run; the README's Python example too where the module is built.
if(NOT CLRT_SANITIZE)
  add_test(NAME "install:consumer" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_install.sh
    ${CMAKE_BINARY_DIR} ${CMAKE_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR}/install_check "${CLRT_PYTHON_EXECUTABLE}")
  set_tests_properties("install:consumer" PROPERTIES TIMEOUT 600 LABELS opencl)
endif()

# The Python module's tests (python/tests, pytest): against the clrt command line on the same
# rays and scenes. PYTHONPATH finds the module in the build tree; pytest writes no cache and
# Python no bytecode into the source tree.
if(CLRT_PYTHON_BUILT AND CLRT_PYTHON_TESTABLE)
  add_test(NAME "python:pytest" COMMAND ${CLRT_PYTHON_EXECUTABLE} -m pytest -q -p no:cacheprovider
    ${CMAKE_SOURCE_DIR}/python/tests WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR})
  set_tests_properties("python:pytest" PROPERTIES TIMEOUT 900 LABELS opencl FIXTURES_REQUIRED kernel_cache ENVIRONMENT
    "PYTHONPATH=$<TARGET_FILE_DIR:clrt_python>;PYTHONDONTWRITEBYTECODE=1;CLRT_BINARY=$<TARGET_FILE:clrt>;CLRT_ASSET_DIR=${CLRT_ASSET_DIR}")
elseif(CLRT_PYTHON_BUILT)
  add_test(NAME "python:pytest" COMMAND ${CMAKE_COMMAND} -E echo "SKIPPED: ${CLRT_PYTHON_EXECUTABLE} lacks numpy or pytest")
  set_tests_properties("python:pytest" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
endif()

# The wheel as a pip user meets it (tests/check_wheel.sh): python3 -m build on pyproject.toml,
# reusing this build directory (only the module target, already built); installed offline into
# a fresh venv that sees the system's numpy; the README's Python example run there with only the
# installed module importable; its stubs, py.typed and shared libraries checked.
if(CLRT_PYTHON_BUILT AND CLRT_PYTHON_TESTABLE)
  add_test(NAME "python:wheel" COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/check_wheel.sh ${CMAKE_SOURCE_DIR}
    ${CMAKE_BINARY_DIR} ${CMAKE_CURRENT_BINARY_DIR}/wheel_check ${CLRT_PYTHON_EXECUTABLE})
  set_tests_properties("python:wheel" PROPERTIES TIMEOUT 600 LABELS opencl)
elseif(CLRT_PYTHON_BUILT)
  add_test(NAME "python:wheel" COMMAND ${CMAKE_COMMAND} -E echo "SKIPPED: ${CLRT_PYTHON_EXECUTABLE} lacks numpy or pytest")
  set_tests_properties("python:wheel" PROPERTIES SKIP_REGULAR_EXPRESSION "SKIPPED")
endif()
