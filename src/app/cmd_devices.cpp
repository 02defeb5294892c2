#include <cstdio>

#include "app.h"

namespace clrt {

void add_devices(CLI::App& app) {
  auto* cmd = app.add_subcommand("devices", "list OpenCL platforms and devices with their limits");
  cmd->callback([] {
    std::vector<DeviceInfo> devices = list_devices();
    if (devices.empty()) std::printf("no OpenCL platform or device found; tracing commands use --device host\n");
    std::string platform;
    for (const DeviceInfo& d : devices) {
      std::string p = d.spec.substr(0, d.spec.rfind(':'));
      if (p != platform) std::printf("platform %s: %s\n", (platform = p).substr(3).c_str(), d.platform_name.c_str());
      std::printf("  %s  %s (%s, %s, %s; ranked as %s)\n", d.spec.c_str(), d.name.c_str(), d.type.c_str(),
                  d.version.c_str(), d.c_version.c_str(), d.rank.c_str());
      std::printf("      %u compute units @ %u MHz, global memory %.0f MiB, max allocation %.0f MiB, local %.0f KiB, "
                  "work-group %zu, fp64 %s, correctly rounded fp32 divide %s, host unified memory %s\n",
                  d.compute_units, d.clock_mhz, d.global_mem / 1048576.0, d.max_alloc / 1048576.0, d.local_mem / 1024.0,
                  d.max_work_group, d.fp64 ? "yes" : "no", d.correctly_rounded_div ? "yes" : "no",
                  d.unified_memory ? "yes" : "no");
    }
    for (const std::string& name : platforms_without_devices())
      std::printf("platform %s: no device%s\n", name.c_str(),
                  name == "rusticl" ? " (Mesa's rusticl lists its CPU device with RUSTICL_ENABLE=llvmpipe)" : "");
    auto [best, why] = auto_device();
    std::printf("--device auto: %s (%s)\n", best.c_str(), why.c_str());
    if (!devices.empty()) {
      auto [cl, cl_why] = cl_device();
      std::printf("--device cl: %s\n", cl.empty() ? ("none: " + cl_why).c_str() : cl.c_str());
    }
  });
}

}  // namespace clrt
