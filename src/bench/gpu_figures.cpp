// gpu_kernel_figures (clrt/bench.h): the trace kernels compiled for an NVIDIA and an AMD GPU
// by Debian's clang 14, and the per-work-item figures its output states.
#include <clrt/bench.h>
#include <clrt/types.h>

#include <unistd.h>

#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "trace/kernel_source.h"

namespace clrt {

namespace {

using nlohmann::json;

/// libclc's generic AMD bitcode (Debian's libclc-15, which rusticl needs too).
constexpr const char* kLibclc = "/usr/lib/clc/amdgcn--amdhsa.bc";

/// Runs a command, returns its output (stdout and stderr); Error naming `tool` on failure.
std::string run_tool(const std::string& tool, const std::string& command) {
  FILE* p = popen((command + " 2>&1").c_str(), "r");
  if (!p) throw Error(tool, "could not be started");
  std::string out;
  char buf[4096];
  size_t n;
  while ((n = fread(buf, 1, sizeof buf, p)) > 0) out.append(buf, n);
  const int rc = pclose(p);
  if (rc != 0) {
    std::string first = out.substr(0, out.find('\n'));
    throw Error(tool, "failed (" + std::string(rc == 127 << 8 ? "not installed" : "status " + std::to_string(rc)) +
                          ")" + (first.empty() ? "" : ": " + first));
  }
  return out;
}

/// The value after `key` on a line of llvm-readelf's YAML notes, or "".
std::string yaml_value(const std::string& line, const std::string& key) {
  size_t at = line.find(key);
  if (at == std::string::npos) return "";
  std::string v = line.substr(at + key.size());
  v.erase(0, v.find_first_not_of(' '));
  return v;
}

/// PTX: every .entry and .func with its __local_depot size (0 without one).
json ptx_figures(const std::string& ptx) {
  json out = json::object();
  std::istringstream in(ptx);
  std::string line, current;
  while (std::getline(in, line)) {
    for (const char* kind : {".entry ", ".func "}) {
      size_t at = line.find(kind);
      if (at == std::string::npos || line.find("//") < at) continue;
      std::string rest = line.substr(at + std::string(kind).size());
      rest.erase(0, rest.find_first_not_of(' '));
      if (rest.rfind("(", 0) == 0) rest = rest.substr(rest.find(')') + 1);  // .func (retval) name(
      rest.erase(0, rest.find_first_not_of(' '));
      current = rest.substr(0, rest.find_first_of("( "));
      if (!current.empty()) out[current] = {{"local_bytes", 0}};
    }
    size_t d = line.find("__local_depot");
    if (d != std::string::npos && line.find(".local") != std::string::npos && !current.empty()) {
      size_t lb = line.find('[', d), rb = line.find(']', d);
      if (lb != std::string::npos && rb != std::string::npos)
        out[current]["local_bytes"] = std::stoul(line.substr(lb + 1, rb - lb - 1));
    }
  }
  return out;
}

/// llvm-readelf --notes of an AMDGPU object: per kernel its private segment, VGPRs and spills.
json amdgpu_figures(const std::string& notes) {
  json out = json::object();
  std::istringstream in(notes);
  std::string line, current;
  json k;
  auto flush = [&] {
    if (!current.empty()) out[current] = k;
  };
  while (std::getline(in, line)) {
    std::string v;
    if (!(v = yaml_value(line, ".name:")).empty() && line.find("- .") == std::string::npos &&
        line.find(".args:") == std::string::npos) {
      // kernel entries carry .name; argument entries (with -cl-kernel-arg-info) are not asked for
      flush();
      current = v, k = json::object();
    } else if (!(v = yaml_value(line, ".private_segment_fixed_size:")).empty()) {
      k["private_bytes"] = std::stoul(v);
    } else if (!(v = yaml_value(line, ".vgpr_count:")).empty()) {
      k["vgprs"] = std::stoul(v);
    } else if (!(v = yaml_value(line, ".vgpr_spill_count:")).empty()) {
      k["vgpr_spills"] = std::stoul(v);
    }
  }
  flush();
  return out;
}

}  // namespace

std::string gpu_kernel_figures() {
  char dir_template[] = "/tmp/clrt_gpu_XXXXXX";
  const char* dir = mkdtemp(dir_template);
  if (!dir) throw Error("gpu_kernel_figures", "no temporary folder");
  const std::string base = std::string(dir) + "/trace";
  {
    std::ofstream f(base + ".cl");
    f << built_in_kernel_source("trace.cl");
  }
  struct Variant {
    const char* name;
    std::vector<std::string> defines;
  };
  const std::vector<Variant> variants = {
      {"binary, TLAS", {"RT_OCCLUSION"}},
      {"binary, single instance", {"RT_OCCLUSION", "RT_SINGLE"}},
      {"wide, TLAS", {"RT_OCCLUSION", "RT_WIDE"}},
      {"wide, single instance", {"RT_OCCLUSION", "RT_WIDE", "RT_SINGLE"}},
      {"compressed, TLAS", {"RT_OCCLUSION", "RT_WIDE", "RT_QUANT"}},
      {"wide packets, TLAS", {"RT_OCCLUSION", "RT_WIDE", "RT_PACKETS"}},
      {"binary GPU walk, TLAS", {"RT_OCCLUSION", "RT_GPU"}},
      {"binary GPU walk, single instance", {"RT_OCCLUSION", "RT_GPU", "RT_SINGLE"}},
      {"binary GPU walk, TLAS, masks and all hits", {"RT_OCCLUSION", "RT_GPU", "RT_MASKS", "RT_ALL"}},
      {"compressed GPU walk, TLAS", {"RT_OCCLUSION", "RT_WIDE", "RT_QUANT", "RT_GPU"}},
      {"compressed GPU walk, single instance", {"RT_OCCLUSION", "RT_WIDE", "RT_QUANT", "RT_GPU", "RT_SINGLE"}},
      {"compressed GPU walk, TLAS, masks and all hits", {"RT_OCCLUSION", "RT_WIDE", "RT_QUANT", "RT_GPU", "RT_MASKS", "RT_ALL"}},
      {"wide GPU walk, TLAS", {"RT_OCCLUSION", "RT_WIDE", "RT_GPU"}},
      {"wide GPU walk, single instance", {"RT_OCCLUSION", "RT_WIDE", "RT_GPU", "RT_SINGLE"}},
      {"wide GPU walk, TLAS, masks and all hits", {"RT_OCCLUSION", "RT_WIDE", "RT_GPU", "RT_MASKS", "RT_ALL"}},
  };
  json out;
  const bool libclc = access(kLibclc, R_OK) == 0 && std::system("clang-15 --version > /dev/null 2>&1") == 0;
  out["libclc"] = libclc ? kLibclc : "";
  const std::string version = run_tool("clang-14", "clang-14 --version");
  out["compiler"] = version.substr(0, version.find('\n'));
  try {
    for (const Variant& v : variants) {
      std::string d;
      for (const std::string& x : v.defines) d += " -D" + x;
      const std::string common = "clang-14 -x cl -cl-std=CL1.2 -O2" + d + " " + base + ".cl";
      run_tool("clang-14", common + " -target nvptx64-nvidia-nvcl -march=sm_80 -S -o " + base + ".ptx");
      std::ifstream ptx(base + ".ptx");
      std::stringstream text;
      text << ptx.rdbuf();
      run_tool("clang-14", common + " -target amdgcn-amd-amdhsa -mcpu=gfx90a -nogpulib -c -o " + base + ".o");
      json j;
      j["variant"] = v.name;
      j["defines"] = v.defines;
      j["nvptx_sm80"] = ptx_figures(text.str());
      j["amdgcn_gfx90a"] = amdgpu_figures(run_tool("llvm-readelf-14", "llvm-readelf-14 --notes " + base + ".o"));
      // With -nogpulib every OpenCL built-in (clz, fabs, vstore8, get_global_id...) is an
      // external call, for which the AMD back end reserves a 16 KB stack and its register
      // budget; linked with a device library (Debian's libclc-15 for clang 15, the one
      // rusticl uses) the calls are inlined and the figures are the kernel's own.
      if (libclc) {
        run_tool("clang-15", "clang-15 -x cl -cl-std=CL1.2 -O2" + d + " " + base +
                                 ".cl -target amdgcn-amd-amdhsa -mcpu=gfx90a -nogpulib -Xclang -mlink-builtin-bitcode "
                                 "-Xclang " + std::string(kLibclc) + " -Wno-linker-warnings -c -o " + base + "-clc.o");
        j["amdgcn_gfx90a_libclc"] =
            amdgpu_figures(run_tool("llvm-readelf-14", "llvm-readelf-14 --notes " + base + "-clc.o"));
      }
      out["variants"].push_back(j);
    }
  } catch (...) {
    std::system(("rm -rf '" + std::string(dir) + "'").c_str());
    throw;
  }
  std::system(("rm -rf '" + std::string(dir) + "'").c_str());
  return out.dump(1);
}

}  // namespace clrt
