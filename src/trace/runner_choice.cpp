#include "runner_choice.h"

#include <algorithm>
#include <cctype>

namespace clrt {

namespace {

std::string lower(std::string s) {
  for (char& c : s) c = char(std::tolower(static_cast<unsigned char>(c)));
  return s;
}

/// A rough throughput figure for devices of one class: compute units x clock.
double size_of(const ClDeviceInfo& d) {
  return double(d.compute_units) * double(std::max<cl_uint>(d.clock_mhz, 1));
}

std::string detail(const ClDeviceInfo& d) {
  std::string s = describe(classify(d));
  s += ", " + std::to_string(d.compute_units) + " compute units";
  if (d.clock_mhz) s += " at " + std::to_string(d.clock_mhz) + " MHz";
  return s;
}

/// The best device whose class is at most `worst`, -1 when none.
int best(const std::vector<ClDeviceInfo>& devices, DeviceClass worst) {
  int chosen = -1;
  for (size_t i = 0; i < devices.size(); ++i) {
    DeviceClass c = classify(devices[i]);
    if (c > worst) continue;
    if (chosen < 0) {
      chosen = int(i);
      continue;
    }
    DeviceClass cc = classify(devices[size_t(chosen)]);
    if (c < cc || (c == cc && size_of(devices[i]) > size_of(devices[size_t(chosen)]))) chosen = int(i);
  }
  return chosen;
}

/// "cl:0:0 (CPU device), cl:1:0 (simulator)" for the devices of classes in [from, to].
std::string passed_over(const std::vector<ClDeviceInfo>& devices, DeviceClass from, DeviceClass to) {
  std::string s;
  for (const ClDeviceInfo& d : devices) {
    DeviceClass c = classify(d);
    if (c < from || c > to) continue;
    if (!s.empty()) s += ", ";
    s += d.spec() + " " + d.name + " (" + describe(c) + ")";
  }
  return s;
}

}  // namespace

bool is_simulator(const ClDeviceInfo& d) {
  std::string names = lower(d.platform_name + " " + d.name);
  for (const char* word : {"oclgrind", "simulat", "emulat"})
    if (names.find(word) != std::string::npos) return true;
  return false;
}

DeviceClass classify(const ClDeviceInfo& d) {
  if (is_simulator(d)) return DeviceClass::simulator;
  if (d.type == "GPU") {
    if (!d.unified_memory) return DeviceClass::discrete_gpu;
    return d.compute_units >= kMinIntegratedComputeUnits ? DeviceClass::integrated_gpu
                                                         : DeviceClass::small_gpu;
  }
  if (d.type == "CPU") return DeviceClass::cpu;
  if (d.type == "accelerator") return DeviceClass::accelerator;
  return DeviceClass::other;
}

const char* describe(DeviceClass c) {
  switch (c) {
    case DeviceClass::discrete_gpu:
      return "discrete GPU";
    case DeviceClass::integrated_gpu:
      return "integrated GPU";
    case DeviceClass::small_gpu:
      return "integrated GPU, few compute units";
    case DeviceClass::accelerator:
      return "accelerator";
    case DeviceClass::cpu:
      return "CPU device, the host tracer's CPU";
    case DeviceClass::other:
      return "unknown device type";
    case DeviceClass::simulator:
      break;
  }
  return "simulator";
}

RunnerChoice choose_runner(const std::vector<ClDeviceInfo>& devices) {
  RunnerChoice r;
  if (devices.empty()) {
    r.why = "auto: no OpenCL device found";
    return r;
  }
  r.index = best(devices, DeviceClass::integrated_gpu);
  if (r.index >= 0) {
    r.why = "auto: " + detail(devices[size_t(r.index)]);
    return r;
  }
  r.why = "auto: no GPU preferred to the host tracer; passed over " +
          passed_over(devices, DeviceClass::small_gpu, DeviceClass::simulator);
  return r;
}

RunnerChoice choose_cl_device(const std::vector<ClDeviceInfo>& devices) {
  RunnerChoice r;
  if (devices.empty()) {
    r.why = "no OpenCL device found";
    return r;
  }
  r.index = best(devices, DeviceClass::other);
  if (r.index < 0) {
    r.why = "no OpenCL device but simulators (" +
            passed_over(devices, DeviceClass::simulator, DeviceClass::simulator) + "); name one as cl:P:D";
    return r;
  }
  r.why = "cl: " + detail(devices[size_t(r.index)]);
  std::string sims = passed_over(devices, DeviceClass::simulator, DeviceClass::simulator);
  if (!sims.empty()) r.why += "; passed over " + sims;
  return r;
}

}  // namespace clrt
