#pragma once
/// Which runner traces when the user does not name one (--device auto, or "cl" for the best
/// OpenCL device): the candidates ranked by what the driver says of them, with the reason.
/// The ranking is a heuristic on device type, memory (discrete or shared with the host),
/// compute units and clock; nothing is timed.
#include <string>
#include <vector>

#include "cl_context.h"

namespace clrt {

/// How a device ranks, best first; the host tracer sits between integrated_gpu and small_gpu.
enum class DeviceClass {
  discrete_gpu,    ///< a GPU with its own memory (CL_DEVICE_HOST_UNIFIED_MEMORY false)
  integrated_gpu,  ///< a GPU sharing host memory, with at least kMinIntegratedComputeUnits
  small_gpu,       ///< an integrated GPU with fewer compute units
  accelerator,     ///< CL_DEVICE_TYPE_ACCELERATOR: speed unknown
  cpu,             ///< an OpenCL CPU device: the host tracer's CPU (PoCL ran at ~0.7x host)
  other,           ///< custom or unknown device types
  simulator,       ///< a simulator or emulator (Oclgrind, ...): chosen only by cl:P:D
};

/// Fewest compute units for which an integrated GPU is preferred to the host tracer.
constexpr unsigned kMinIntegratedComputeUnits = 8;

/// True for devices that simulate or emulate hardware: Oclgrind, and any platform or device
/// whose name contains "simulat" or "emulat" (case-insensitive), e.g. Intel's FPGA emulator.
bool is_simulator(const ClDeviceInfo& d);

/// The class of a device (simulator first, whatever type it reports).
DeviceClass classify(const ClDeviceInfo& d);

/// Short words for a class, e.g. "discrete GPU".
const char* describe(DeviceClass c);

/// A choice: an index into the list ranked, or -1 for the host tracer (choose_runner) or for
/// no usable device (choose_cl_device); `why` says why in words for `device: NAME (WHY)`.
struct RunnerChoice {
  int index = -1;
  std::string why;
  bool host() const { return index < 0; }
};

/// --device auto: the best discrete GPU, else the best integrated GPU with enough compute
/// units, else the host tracer (CPU devices, accelerators, small GPUs and simulators are not
/// preferred to it). Among equals the larger compute units x clock wins, then list order.
RunnerChoice choose_runner(const std::vector<ClDeviceInfo>& devices);

/// --device cl: the best OpenCL device by the same ranking, CPU devices included, simulators
/// never; index -1 when there is none, with `why` saying what was found.
RunnerChoice choose_cl_device(const std::vector<ClDeviceInfo>& devices);

}  // namespace clrt
