#pragma once
/// Access to the OpenCL device for the device tests (the one --device cl opens). Where none
/// exists but simulators, a test
/// prints why and exits with 77, which ctest reports as skipped (never as passed); with
/// CLRT_REQUIRE_OPENCL=1 (set by test.sh, so in CI) the absence is a failure instead.
#include <doctest/doctest.h>

#include <algorithm>
#include <cstdlib>
#include <map>
#include <memory>
#include <string>
#include <vector>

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

/// The device suites' devices: one context for each OpenCL implementation installed (each
/// platform's best device by choose_cl_device, never a simulator: PoCL, Mesa's rusticl with
/// the llvmpipe device test_main.cc enables, a GPU driver), the one cl_context_or_skip() opens
/// first. Skips or fails as cl_context_or_skip() does where there is none.
inline std::vector<std::shared_ptr<ClContext>> cl_contexts_or_skip() {
  static std::vector<std::shared_ptr<ClContext>> all;
  if (!all.empty()) return all;
  std::shared_ptr<ClContext> first = cl_context_or_skip();
  all.push_back(first);
  std::map<int, std::vector<ClDeviceInfo>> platforms;
  for (const ClDeviceInfo& d : list_cl_devices()) platforms[d.platform].push_back(d);
  for (const auto& [platform, devices] : platforms) {
    RunnerChoice choice = choose_cl_device(devices);
    if (platform != first->info().platform && !choice.host())
      all.push_back(std::make_shared<ClContext>(devices[size_t(choice.index)].spec()));
  }
  return all;
}

/// "PoCL cl:0:0 pthread-..." for messages: which implementation a result is from.
inline std::string describe(const ClContext& c) {
  return c.info().platform_name + " " + c.info().spec() + " " + c.info().name;
}

/// Whether a device can give the host tracer's answers bit for bit: division and square root
/// correctly rounded (the host's IEEE float), as clrt builds the kernels with
/// -cl-fp32-correctly-rounded-divide-sqrt where the device offers it. Where not, says so once
/// per device and returns false: the callers then hold the device to calibrated tolerances.
inline bool bit_exact(const ClContext& c) {
  if (c.info().correctly_rounded_div) return true;
  static std::vector<std::string> said;
  std::string name = describe(c);
  if (std::find(said.begin(), said.end(), name) == said.end()) {
    said.push_back(name);
    MESSAGE(name << ": no correctly rounded divide" << std::string(c.info().fp64 ? "" : ", no fp64")
                 << ", so not bit-identical to the host: its answers are held to the calibrated tolerances");
  }
  return false;
}

}  // namespace clrt::test
