#include "cl_context.h"

#include <clrt/names.h>

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>

#include "core/error.h"
#include "core/file_util.h"
#include "core/format.h"
#include "core/timer.h"
#include "kernel_source.h"
#include "runner_choice.h"

namespace clrt {

const char* cl_error_name(cl_int code) {
  switch (code) {
#define CLRT_CASE(c) \
  case c:            \
    return #c;
    CLRT_CASE(CL_SUCCESS) CLRT_CASE(CL_DEVICE_NOT_FOUND) CLRT_CASE(CL_DEVICE_NOT_AVAILABLE)
    CLRT_CASE(CL_COMPILER_NOT_AVAILABLE) CLRT_CASE(CL_MEM_OBJECT_ALLOCATION_FAILURE)
    CLRT_CASE(CL_OUT_OF_RESOURCES) CLRT_CASE(CL_OUT_OF_HOST_MEMORY)
    CLRT_CASE(CL_PROFILING_INFO_NOT_AVAILABLE) CLRT_CASE(CL_BUILD_PROGRAM_FAILURE)
    CLRT_CASE(CL_INVALID_VALUE) CLRT_CASE(CL_INVALID_DEVICE) CLRT_CASE(CL_INVALID_CONTEXT)
    CLRT_CASE(CL_INVALID_COMMAND_QUEUE) CLRT_CASE(CL_INVALID_MEM_OBJECT)
    CLRT_CASE(CL_INVALID_BUILD_OPTIONS) CLRT_CASE(CL_INVALID_PROGRAM)
    CLRT_CASE(CL_INVALID_PROGRAM_EXECUTABLE) CLRT_CASE(CL_INVALID_KERNEL_NAME)
    CLRT_CASE(CL_INVALID_KERNEL) CLRT_CASE(CL_INVALID_ARG_INDEX) CLRT_CASE(CL_INVALID_ARG_VALUE)
    CLRT_CASE(CL_INVALID_ARG_SIZE) CLRT_CASE(CL_INVALID_KERNEL_ARGS)
    CLRT_CASE(CL_INVALID_WORK_DIMENSION) CLRT_CASE(CL_INVALID_WORK_GROUP_SIZE)
    CLRT_CASE(CL_INVALID_GLOBAL_WORK_SIZE) CLRT_CASE(CL_INVALID_BUFFER_SIZE)
    CLRT_CASE(CL_INVALID_PLATFORM) CLRT_CASE(CL_INVALID_OPERATION)
#undef CLRT_CASE
    default:
      return "unknown OpenCL error";
  }
}

std::vector<ClDeviceInfo> list_cl_devices(std::vector<std::string>* empty_platforms) {
  // The test suites' check of their labels: the sanitizer stage of test.sh runs the tests
  // without the ctest label "opencl" with leak checking on and this variable set, and a
  // process that loads the OpenCL drivers there would crash LeakSanitizer at exit, so it stops
  // here at once, saying so, instead (every OpenCL call of clrt starts with this function).
  if (const char* forbid = std::getenv("CLRT_TEST_FORBID_OPENCL"); forbid && *forbid && std::string(forbid) != "0") {
    std::fprintf(stderr, "clrt: this process opens OpenCL but runs with CLRT_TEST_FORBID_OPENCL=%s: its test needs "
                         "the ctest label 'opencl'\n", forbid);
    std::abort();
  }
  std::vector<ClDeviceInfo> out;
  std::vector<cl::Platform> platforms;
  try {
    cl::Platform::get(&platforms);
  } catch (const cl::Error&) {
    return out;  // no ICD loader platform: no OpenCL here
  }
  for (size_t p = 0; p < platforms.size(); ++p) {
    std::vector<cl::Device> devices;
    try {
      platforms[p].getDevices(CL_DEVICE_TYPE_ALL, &devices);
    } catch (const cl::Error&) {
      devices.clear();  // CL_DEVICE_NOT_FOUND
    }
    if (devices.empty() && empty_platforms) empty_platforms->push_back(platforms[p].getInfo<CL_PLATFORM_NAME>());
    for (size_t d = 0; d < devices.size(); ++d) {
      const cl::Device& dev = devices[d];
      ClDeviceInfo i;
      i.platform = int(p);
      i.device = int(d);
      i.platform_name = platforms[p].getInfo<CL_PLATFORM_NAME>();
      i.name = dev.getInfo<CL_DEVICE_NAME>();
      i.version = dev.getInfo<CL_DEVICE_VERSION>();
      i.c_version = dev.getInfo<CL_DEVICE_OPENCL_C_VERSION>();
      cl_device_type t = dev.getInfo<CL_DEVICE_TYPE>();
      i.type = (t & CL_DEVICE_TYPE_GPU) ? "GPU" : (t & CL_DEVICE_TYPE_CPU) ? "CPU" : (t & CL_DEVICE_TYPE_ACCELERATOR) ? "accelerator" : "other";
      i.compute_units = dev.getInfo<CL_DEVICE_MAX_COMPUTE_UNITS>();
      i.clock_mhz = dev.getInfo<CL_DEVICE_MAX_CLOCK_FREQUENCY>();
      i.global_mem = dev.getInfo<CL_DEVICE_GLOBAL_MEM_SIZE>();
      i.max_alloc = dev.getInfo<CL_DEVICE_MAX_MEM_ALLOC_SIZE>();
      i.local_mem = dev.getInfo<CL_DEVICE_LOCAL_MEM_SIZE>();
      i.max_work_group = dev.getInfo<CL_DEVICE_MAX_WORK_GROUP_SIZE>();
      i.fp64 = dev.getInfo<CL_DEVICE_DOUBLE_FP_CONFIG>() != 0;
      i.correctly_rounded_div = (dev.getInfo<CL_DEVICE_SINGLE_FP_CONFIG>() & CL_FP_CORRECTLY_ROUNDED_DIVIDE_SQRT) != 0;
      i.unified_memory = dev.getInfo<CL_DEVICE_HOST_UNIFIED_MEMORY>() != 0;
      out.push_back(i);
    }
  }
  return out;
}

std::string kernel_dir() {
  const char* env = std::getenv("CLRT_KERNEL_DIR");
  return env ? env : "";
}

ClContext::ClContext(const std::string& spec) : kernel_folder_(kernel_dir()) {
  std::vector<ClDeviceInfo> devices = list_cl_devices();
  if (devices.empty()) throw Error(spec, "no OpenCL device found (is an ICD such as pocl-opencl-icd installed?)");
  const ClDeviceInfo* chosen = nullptr;
  const DeviceSpec asked = parse_device_spec(spec);
  if (asked.kind == DeviceSpec::Kind::best_cl) {
    RunnerChoice choice = choose_cl_device(devices);
    if (choice.host()) throw Error(spec, choice.why);
    chosen = &devices[size_t(choice.index)];
    why_ = choice.why;
  } else if (asked.kind == DeviceSpec::Kind::indexed) {
    for (const ClDeviceInfo& i : devices)
      if (i.platform == asked.platform && i.device == asked.device) chosen = &i;
    if (!chosen) throw Error(spec, "no such OpenCL device (see clrt devices)");
  } else {
    throw Error("device", "'" + spec + "' names no OpenCL device (cl or cl:P:D)");
  }
  info_ = *chosen;
  std::vector<cl::Platform> platforms;
  cl::Platform::get(&platforms);
  std::vector<cl::Device> devs;
  platforms[size_t(info_.platform)].getDevices(CL_DEVICE_TYPE_ALL, &devs);
  device_ = devs[size_t(info_.device)];
  guard("clCreateContext", [&] {
    context_ = cl::Context(device_);
    return 0;
  });
  try {
    queue_ = cl::CommandQueue(context_, device_, CL_QUEUE_PROFILING_ENABLE);
  } catch (const cl::Error& e) {
    // A device without a profiling queue still traces; kernel_ms times it by the host clock.
    guard("clCreateCommandQueue", [&] {
      queue_ = cl::CommandQueue(context_, device_, 0);
      return 0;
    });
    clock_note_ = std::string("kernel time from the host clock: the device has no profiling queue (") +
                  cl_error_name(e.err()) + ")";
  }
}

void ClContext::throw_cl(const std::string& what, cl_int code) const {
  bool memory = code == CL_MEM_OBJECT_ALLOCATION_FAILURE || code == CL_OUT_OF_RESOURCES || code == CL_OUT_OF_HOST_MEMORY;
  throw Error(info_.spec() + " " + info_.name, (memory ? "out of device memory: " : "") + what + " failed: " +
                                                   cl_error_name(code) + " (" + std::to_string(code) + ")");
}

std::string untrusted_profile(const ProfileTimes& p, double host_ms) {
  // rusticl's llvmpipe (Mesa 22.3) reads 0, 1, 2, 3: a counter, not a clock.
  if (p.queued == 0 || p.submit == 0 || p.start == 0 || p.end == 0) return "the device's profiling timestamps read 0";
  if (!(p.queued <= p.submit && p.submit <= p.start && p.start <= p.end))
    return "the device's profiling timestamps are out of order (queued, submit, start, end)";
  // A kernel cannot run longer than the enqueue-to-finish interval around it (plus 1 ms for
  // the host timer's own granularity).
  double span_ms = double(p.end - p.start) * 1e-6;
  if (span_ms > host_ms + 1.0)
    return "the device's profiling timestamps span " + format_significant(span_ms) + " ms, more than the " +
           format_significant(host_ms) + " ms the host saw";
  return "";
}

double ClContext::kernel_ms(const cl::Event& finished, double host_ms) {
  if (!clock_note_.empty()) return host_ms;
  std::string why;
  try {
    ProfileTimes p{finished.getProfilingInfo<CL_PROFILING_COMMAND_QUEUED>(),
                   finished.getProfilingInfo<CL_PROFILING_COMMAND_SUBMIT>(),
                   finished.getProfilingInfo<CL_PROFILING_COMMAND_START>(),
                   finished.getProfilingInfo<CL_PROFILING_COMMAND_END>()};
    why = untrusted_profile(p, host_ms);
    if (why.empty()) return double(p.end - p.start) * 1e-6;
  } catch (const cl::Error& e) {
    why = std::string("the device gives no profiling information (") + cl_error_name(e.err()) + ")";
  }
  clock_note_ = "kernel time from the host clock: " + why;
  return host_ms;
}

namespace {

/// Holds stderr in a temporary file for its lifetime: a driver's compiler may print its own
/// diagnostics there ("2 errors generated."), which belong in the one error line instead.
class StderrCapture {
 public:
  StderrCapture() {
    std::fflush(stderr);
    file_ = std::tmpfile();
    saved_ = file_ ? dup(2) : -1;
    if (saved_ >= 0) dup2(fileno(file_), 2);
  }
  ~StderrCapture() { release(); }
  /// Restores stderr and returns what was written meanwhile.
  std::string release() {
    std::string text;
    if (saved_ >= 0) {
      std::fflush(stderr);
      dup2(saved_, 2);
      close(saved_);
      saved_ = -1;
      std::rewind(file_);
      char buf[4096];
      size_t n;
      while ((n = std::fread(buf, 1, sizeof buf, file_)) > 0) text.append(buf, n);
    }
    if (file_) std::fclose(file_), file_ = nullptr;
    return text;
  }

 private:
  std::FILE* file_ = nullptr;
  int saved_ = -1;
};

/// The text on one line: newlines and runs of blanks become single spaces.
std::string one_line(const std::string& s) {
  std::string out;
  for (char c : s) {
    if (c == '\n' || c == '\r' || c == '\t') c = ' ';
    if (c == ' ' && (out.empty() || out.back() == ' ')) continue;
    out += c;
  }
  while (!out.empty() && out.back() == ' ') out.pop_back();
  return out;
}

}  // namespace

cl::Program& ClContext::program(const std::string& file, const std::vector<std::string>& defines) {
  bool built_in = kernel_folder_.empty();
  std::string options = "-cl-std=CL1.2";
  if (!built_in) options += " -I " + kernel_folder_;
  if (info_.correctly_rounded_div) options += " -cl-fp32-correctly-rounded-divide-sqrt";
  for (const std::string& d : defines) options += " -D" + d;
  // The options hold the folder, if any; the built-in sources cannot change during a run.
  std::string key = (built_in ? "built-in|" : "folder|") + file + "|" + options;
  auto it = programs_.find(key);
  if (it != programs_.end()) return it->second;
  std::string path = built_in ? "kernels/" + file + " (built in)" : kernel_folder_ + "/" + file;
  std::string source = built_in ? built_in_kernel_source(file) : read_file(path);
  Timer timer;
  cl::Program program;
  StderrCapture capture;
  try {
    program = cl::Program(context_, source);
    program.build({device_}, options.c_str());
  } catch (const cl::Error& e) {
    std::string log;
    try {
      log = program.getBuildInfo<CL_PROGRAM_BUILD_LOG>(device_);
    } catch (const cl::Error&) {
    }
    std::string printed = capture.release();
    if (log.empty()) log = printed;
    log = one_line(log);
    throw Error(path, std::string("clBuildProgram failed on ") + info_.name + ": " + cl_error_name(e.err()) +
                          (log.empty() ? "" : "; build log: " + log));
  }
  std::string printed = capture.release();
  if (!printed.empty()) std::fputs(printed.c_str(), stderr);  // warnings of a build that worked
  last_build_ms_ = timer.ms();
  return programs_.emplace(key, program).first->second;
}

namespace {

/// What a buffer's destructor callback gives back to its context's count.
struct Release {
  std::shared_ptr<std::atomic<size_t>> live;
  size_t bytes;
};

void CL_CALLBACK release_buffer(cl_mem, void* user) {
  std::unique_ptr<Release> r(static_cast<Release*>(user));
  r->live->fetch_sub(r->bytes);
}

std::string mib(size_t bytes) { return std::to_string((bytes + (1u << 20) - 1) >> 20) + " MiB"; }

}  // namespace

cl::Buffer ClContext::buffer(cl_mem_flags flags, size_t bytes, const std::string& what) {
  return make_buffer(flags, std::max<size_t>(bytes, 16), what, nullptr);
}

cl::Buffer ClContext::wrap(cl_mem_flags flags, void* host, size_t bytes, const std::string& what) {
  if (!host || !bytes) throw Error(info_.spec() + " " + info_.name, "buffer '" + what + "' over no host memory");
  return make_buffer(flags | CL_MEM_USE_HOST_PTR, bytes, what, host);
}

cl::Buffer ClContext::make_buffer(cl_mem_flags flags, size_t size, const std::string& what, void* host) {
  if (size > info_.max_alloc)
    throw Error(info_.spec() + " " + info_.name, "out of device memory: buffer '" + what + "' needs " + mib(size) +
                                                     ", more than CL_DEVICE_MAX_MEM_ALLOC_SIZE (" + mib(info_.max_alloc) + ")");
  size_t live = *live_bytes_;
  if (size > info_.global_mem || live > info_.global_mem - size)
    throw Error(info_.spec() + " " + info_.name,
                "out of device memory: buffer '" + what + "' needs " + mib(size) + " with " + mib(live) +
                    " already in use, more than CL_DEVICE_GLOBAL_MEM_SIZE (" + mib(info_.global_mem) + ")");
  cl::Buffer b = guard("clCreateBuffer", [&] { return cl::Buffer(context_, flags, size, host); });
  auto* r = new Release{live_bytes_, size};
  cl_int err = clSetMemObjectDestructorCallback(b(), release_buffer, r);
  if (err != CL_SUCCESS) {
    delete r;
    throw_cl("clSetMemObjectDestructorCallback", err);
  }
  *live_bytes_ += size;
  return b;
}

void ClContext::write(const cl::Buffer& buffer, const void* data, size_t bytes) {
  if (bytes) guard("clEnqueueWriteBuffer", [&] { return queue_.enqueueWriteBuffer(buffer, CL_TRUE, 0, bytes, data); });
}

cl::Buffer ClContext::share(const void* data, size_t bytes, const std::string& what) {
  // A CPU device reads the host's arrays in place: PoCL spent 234 ms copying the 871k dragon's
  // 100 MB of arrays into fresh buffers (their 4 KB pages faulted in one by one), for a trace
  // of 20 ms.
  if (info_.type != "CPU" || !data || !bytes) return upload(CL_MEM_READ_ONLY, data, bytes, what);
  cl::Buffer b = wrap(CL_MEM_READ_ONLY, const_cast<void*>(data), bytes, what);
  upload_counts_[what]++;
  return b;
}

cl::Buffer ClContext::upload(cl_mem_flags flags, const void* data, size_t bytes, const std::string& what) {
  cl::Buffer b = buffer(flags, bytes, what);
  write(b, data, bytes);
  upload_counts_[what]++;
  return b;
}

}  // namespace clrt
