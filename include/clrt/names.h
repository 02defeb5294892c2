#pragma once
/// clrt's vocabulary, defined once: the names of the BVH layouts, the build qualities, the TLAS
/// builders and the device specs, as the command line, the scene files, the OpenCL context and
/// the Python module spell them. Nothing else parses these strings. A refused name throws
/// clrt::Error naming the argument and the value ("layout: 'fast' is not binary, wide or
/// compressed"); the command line adds its flag.
#include <string>
#include <vector>

#include "types.h"

namespace clrt {

/// "binary", "wide", "compressed".
const char* layout_name(Layout layout);
/// Every layout's name, in the enum's order.
std::vector<std::string> layout_names();
/// The layout of a name; Error(argument, ...) for any other string.
Layout parse_layout(const std::string& name, const std::string& argument = "layout");
/// Why the default layout (wide, for every device) is the default: the measurement it rests on.
const char* default_layout_reason();

/// "auto", "on", "off".
const char* packets_name(Packets packets);
std::vector<std::string> packets_names();
Packets parse_packets(const std::string& name, const std::string& argument = "packets");
/// A 32-bit visibility mask written as a decimal integer (0 .. 4294967295) or in hex ("0xff");
/// anything else is Error(argument, ...).
uint32_t parse_mask(const std::string& text, const std::string& argument = "mask");

/// "fast", "medium", "high".
const char* quality_name(BuildQuality quality);
std::vector<std::string> quality_names();
BuildQuality parse_quality(const std::string& name, const std::string& argument = "quality");

/// "sah" (the binned SAH) and "ploc".
const char* tlas_builder_name(TlasBuilder builder);
std::vector<std::string> tlas_builder_names();
TlasBuilder parse_tlas_builder(const std::string& name, const std::string& argument = "tlas");

/// A device spec: "host" (the host tracer), "host:double" (the same walk in double precision,
/// over the binary layout), "auto" (the runner the library ranks first), "cl" (the best OpenCL
/// device, never a simulator) or "cl:P:D" (platform P's device D, any).
struct DeviceSpec {
  enum class Kind { host, automatic, best_cl, indexed, host_double } kind = Kind::automatic;
  int platform = -1, device = -1;  ///< for indexed
};
/// "host", "host:double", "auto", "cl" or "cl:P:D".
std::string device_spec_name(const DeviceSpec& spec);
/// Parses a spec (P and D: up to 9 digits each); Error(argument, ...) for anything else. Whether
/// cl:P:D names an installed device is found out when it is opened.
DeviceSpec parse_device_spec(const std::string& spec, const std::string& argument = "device");
/// The forms a device spec takes, for messages and help texts: "host, host:double, auto, cl or
/// cl:P:D".
const char* device_spec_forms();

}  // namespace clrt
