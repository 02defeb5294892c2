#pragma once
/// Access to the OpenCL device for the device tests (the one --device cl opens). Where none
/// exists but simulators, a test
/// prints why and exits with 77, which ctest reports as skipped (never as passed); with
/// CLRT_REQUIRE_OPENCL=1 (set by test.sh, so in CI) the absence is a failure instead.
#include <doctest/doctest.h>

#include <cstdlib>
#include <memory>

#include "trace/cl_context.h"
#include "trace/runner_choice.h"

namespace clrt::test {

inline std::shared_ptr<ClContext> cl_context_or_skip() {
  static std::shared_ptr<ClContext> ctx;
  if (ctx) return ctx;
  RunnerChoice choice = choose_cl_device(list_cl_devices());
  if (choice.host()) {
    const char* req = std::getenv("CLRT_REQUIRE_OPENCL");
    if (req && std::string(req) == "1") FAIL("no OpenCL device (" << choice.why << "), but CLRT_REQUIRE_OPENCL=1");
    MESSAGE("SKIPPED: " << choice.why << " on this machine");
    std::exit(77);
  }
  ctx = std::make_shared<ClContext>("cl");
  return ctx;
}

}  // namespace clrt::test
