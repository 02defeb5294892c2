// Which runner --device auto and --device cl choose, on synthetic device lists.
#include <doctest/doctest.h>

#include "trace/runner_choice.h"

using namespace clrt;

namespace {

ClDeviceInfo device(int platform, const std::string& platform_name, const std::string& name,
                    const std::string& type, bool unified, cl_uint units, cl_uint mhz) {
  ClDeviceInfo d;
  d.platform = platform;
  d.platform_name = platform_name;
  d.name = name;
  d.type = type;
  d.unified_memory = unified;
  d.compute_units = units;
  d.clock_mhz = mhz;
  return d;
}

ClDeviceInfo pocl() {
  return device(0, "Portable Computing Language", "cpu-haswell-Intel(R) Xeon(R)", "CPU", true, 2, 3000);
}
/// Mesa's rusticl with RUSTICL_ENABLE=llvmpipe, as clrt devices lists it here.
ClDeviceInfo rusticl() { return device(4, "rusticl", "llvmpipe (LLVM 15.0.6, 256 bits)", "CPU", true, 8, 300); }
ClDeviceInfo oclgrind() { return device(1, "Oclgrind", "Oclgrind Simulator", "GPU", false, 1, 1); }
ClDeviceInfo nvidia() { return device(2, "NVIDIA CUDA", "NVIDIA H100 80GB HBM3", "GPU", false, 132, 1980); }
ClDeviceInfo intel_igpu(cl_uint units) {
  return device(3, "Intel(R) OpenCL Graphics", "Intel(R) UHD Graphics 620", "GPU", true, units, 1150);
}

}  // namespace

TEST_CASE("simulators and emulators are recognised by name, whatever type they report") {
  CHECK(is_simulator(oclgrind()));
  CHECK(is_simulator(device(0, "Intel(R) FPGA Emulation Platform for OpenCL(TM)",
                            "Intel(R) FPGA Emulation Device", "accelerator", true, 2, 3000)));
  CHECK(is_simulator(device(0, "Some SDK", "Acme GPU Simulator", "GPU", false, 64, 1000)));
  CHECK_FALSE(is_simulator(pocl()));
  CHECK_FALSE(is_simulator(nvidia()));
  CHECK(classify(oclgrind()) == DeviceClass::simulator);
  CHECK(classify(pocl()) == DeviceClass::cpu);
  CHECK(classify(nvidia()) == DeviceClass::discrete_gpu);
  CHECK(classify(intel_igpu(24)) == DeviceClass::integrated_gpu);
  CHECK(classify(intel_igpu(kMinIntegratedComputeUnits - 1)) == DeviceClass::small_gpu);
}

TEST_CASE("auto: Oclgrind (a 'GPU') and PoCL on the host's CPU give the host tracer") {
  RunnerChoice r = choose_runner({pocl(), oclgrind()});
  CHECK_MESSAGE(r.host(), "chose device " << r.index << ": " << r.why);
  CHECK_MESSAGE(r.why.find("cl:0:0") != std::string::npos, r.why);
  CHECK_MESSAGE(r.why.find("simulator") != std::string::npos, r.why);
  // The simulator listed first changes nothing.
  CHECK(choose_runner({oclgrind(), pocl()}).host());
  CHECK(choose_runner({pocl()}).host());
}

TEST_CASE("auto: no OpenCL device gives the host tracer, saying so") {
  RunnerChoice r = choose_runner({});
  CHECK(r.host());
  CHECK(r.why == "auto: no OpenCL device found");
}

TEST_CASE("auto: a discrete GPU wins over PoCL and a simulator, wherever it is listed") {
  for (int at = 0; at < 3; ++at) {
    std::vector<ClDeviceInfo> list = {pocl(), oclgrind()};
    list.insert(list.begin() + at, nvidia());
    RunnerChoice r = choose_runner(list);
    CHECK_MESSAGE(r.index == at, "GPU at " << at << ", chose " << r.index << ": " << r.why);
    CHECK_MESSAGE(r.why.find("discrete GPU") != std::string::npos, r.why);
  }
}

TEST_CASE("auto: a discrete GPU before an integrated one, and an integrated one needs enough compute units") {
  CHECK(choose_runner({intel_igpu(96), nvidia()}).index == 1);
  RunnerChoice igpu = choose_runner({pocl(), intel_igpu(24)});
  CHECK_MESSAGE(igpu.index == 1, igpu.why);
  CHECK_MESSAGE(igpu.why.find("integrated GPU") != std::string::npos, igpu.why);
  RunnerChoice small = choose_runner({pocl(), intel_igpu(kMinIntegratedComputeUnits - 1)});
  CHECK_MESSAGE(small.host(), small.why);
}

TEST_CASE("auto: among discrete GPUs the larger (compute units x clock) wins, ties go to list order") {
  ClDeviceInfo small = device(0, "AMD Accelerated Parallel Processing", "gfx1030", "GPU", false, 40, 2000);
  ClDeviceInfo big = device(0, "AMD Accelerated Parallel Processing", "gfx1100", "GPU", false, 96, 2500);
  CHECK(choose_runner({small, big}).index == 1);
  CHECK(choose_runner({big, small}).index == 0);
  CHECK(choose_runner({small, small}).index == 0);
}

TEST_CASE("auto: accelerators and unknown device types do not beat the host tracer") {
  CHECK(choose_runner({device(0, "Xilinx", "xilinx_u250", "accelerator", false, 1, 300)}).host());
  CHECK(choose_runner({device(0, "Custom", "thing", "other", false, 16, 1000)}).host());
}

TEST_CASE("auto: two CPU implementations (PoCL and rusticl) give the host tracer, naming both") {
  // Measured: the host tracer 4.35, PoCL 3.68 and rusticl 0.164 Mrays/s on the armadillos' camera
  // rays (2026-12-21): a CPU device does not beat the host on its own CPU.
  for (const std::vector<ClDeviceInfo>& list : {std::vector<ClDeviceInfo>{pocl(), rusticl()}, {rusticl(), pocl()}}) {
    RunnerChoice r = choose_runner(list);
    CHECK_MESSAGE(r.host(), "chose device " << r.index << ": " << r.why);
    CHECK_MESSAGE(r.why.find("cl:0:0") != std::string::npos, r.why);
    CHECK_MESSAGE(r.why.find("cl:4:0 llvmpipe") != std::string::npos, r.why);
    // cl: the larger of the two by compute units x clock (PoCL's 2 x 3000 against 8 x 300).
    RunnerChoice cl = choose_cl_device(list);
    REQUIRE(cl.index >= 0);
    CHECK_MESSAGE(list[size_t(cl.index)].platform_name == "Portable Computing Language", cl.why);
  }
}

TEST_CASE("cl: the best OpenCL device, CPU devices included, never a simulator") {
  RunnerChoice r = choose_cl_device({oclgrind(), pocl()});
  CHECK_MESSAGE(r.index == 1, r.why);
  CHECK_MESSAGE(r.why.find("CPU device") != std::string::npos, r.why);
  CHECK_MESSAGE(r.why.find("Oclgrind") != std::string::npos, r.why);
  CHECK(choose_cl_device({pocl(), nvidia()}).index == 1);
  CHECK(choose_cl_device({pocl(), intel_igpu(4)}).index == 1);  // a small GPU still before a CPU device
  RunnerChoice none = choose_cl_device({oclgrind()});
  CHECK(none.index == -1);
  CHECK_MESSAGE(none.why.find("cl:P:D") != std::string::npos, none.why);
  CHECK(choose_cl_device({}).index == -1);
}

TEST_CASE("kernel times: profiling timestamps that read 0, run backwards or outlast the host's clock are not trusted") {
  const double host_ms = 5.0;
  // 2 ms on the device, inside the 5 ms the host saw: trusted.
  CHECK(untrusted_profile({100, 200, 1000000, 3000000}, host_ms).empty());
  // Equal timestamps: a kernel too short for the timer, still in order.
  CHECK(untrusted_profile({100, 200, 300, 300}, host_ms).empty());
  // rusticl's llvmpipe: queued 0, then 1, 2, 3 ns.
  CHECK(untrusted_profile({0, 1, 2, 3}, host_ms) == "the device's profiling timestamps read 0");
  CHECK(untrusted_profile({0, 0, 0, 0}, host_ms) == "the device's profiling timestamps read 0");
  CHECK(untrusted_profile({100, 200, 0, 400}, host_ms) == "the device's profiling timestamps read 0");
  CHECK(untrusted_profile({100, 200, 300, 0}, host_ms) == "the device's profiling timestamps read 0");
  // Out of order: end before start, start before submit, submit before queued.
  for (ProfileTimes p : {ProfileTimes{100, 200, 400, 300}, ProfileTimes{100, 300, 200, 400}, ProfileTimes{300, 200, 400, 500}})
    CHECK(untrusted_profile(p, host_ms).find("out of order") != std::string::npos);
  // 6.1 ms of device time inside 5 ms of host time (granularity allows 1 ms more).
  CHECK(untrusted_profile({100, 200, 1000000, 7100000}, host_ms) ==
        "the device's profiling timestamps span 6.10 ms, more than the 5.00 ms the host saw");
  CHECK(untrusted_profile({100, 200, 1000000, 6900000}, host_ms).empty());
}
