#pragma once
/// OpenCL behind a small class: device discovery and choice, one context and in-order
/// profiling queue, programs built from the kernel sources (those built into the library, or
/// a folder's: kernel_dir()) once per variant and run, and errors turned into clrt::Error with
/// the failing call, the error name and any build log.
#include <atomic>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <CL/opencl.hpp>
#include <clrt/names.h>

namespace clrt {

/// One device as `clrt devices` lists it.
struct ClDeviceInfo {
  int platform = 0, device = 0;
  std::string platform_name, name, version, c_version, type;
  cl_uint compute_units = 0, clock_mhz = 0;
  cl_ulong global_mem = 0, max_alloc = 0, local_mem = 0;
  size_t max_work_group = 0;
  bool fp64 = false, correctly_rounded_div = false;
  bool unified_memory = false;  ///< CL_DEVICE_HOST_UNIFIED_MEMORY: shares the host's memory
  /// A CPU device or one sharing the host's memory: buffers over host memory need no copy.
  bool host_memory() const { return unified_memory || type == "CPU"; }
  std::string spec() const { return device_spec_name({DeviceSpec::Kind::indexed, platform, device}); }
};

/// Every OpenCL device of every platform (empty when there is no ICD or no platform).
/// `empty_platforms`, when given, receives the names of the platforms that list no device (Mesa's
/// rusticl until RUSTICL_ENABLE names a driver, Clover without a GPU).
std::vector<ClDeviceInfo> list_cl_devices(std::vector<std::string>* empty_platforms = nullptr);

/// A finished command's profiling timestamps (CL_PROFILING_COMMAND_*), in device nanoseconds.
struct ProfileTimes {
  cl_ulong queued = 0, submit = 0, start = 0, end = 0;
};

/// Why a kernel's profiling timestamps cannot be trusted as its run time, given the `host_ms`
/// the host clock saw around its enqueue and finish: any of them reads 0, they run out of order, or span
/// more than the host saw (1 ms granted to the host timer). Empty when they can.
std::string untrusted_profile(const ProfileTimes& times, double host_ms);

/// Name of an OpenCL error code (CL_OUT_OF_RESOURCES, ...).
const char* cl_error_name(cl_int code);

class ClContext {
 public:
  /// Opens the device named by spec: "cl" (the best device by choose_cl_device: GPUs first,
  /// never a simulator) or "cl:P:D" (any device, simulators included). Throws Error when
  /// there is none.
  explicit ClContext(const std::string& spec);

  const ClDeviceInfo& info() const { return info_; }
  /// Why this device: choose_cl_device's reason for "cl", "as asked" for "cl:P:D".
  const std::string& why() const { return why_; }
  cl::Context& context() { return context_; }
  cl::CommandQueue& queue() { return queue_; }
  const cl::Device& device() const { return device_; }

  /// Program from a kernels/ file with -D defines (e.g. {"RT_SINGLE"}), built once per
  /// (source, file, defines) during this run; records the build time of the first build.
  /// The source is the built-in copy (built_in_kernel_source: includes expanded on the host)
  /// or, when kernel_folder() is set, the folder's file, built with -I that folder. A failed
  /// build throws Error naming the file ("kernels/trace.cl (built in)" or the folder's path).
  cl::Program& program(const std::string& file, const std::vector<std::string>& defines);
  double last_build_ms() const { return last_build_ms_; }
  /// The folder program() reads the kernels from, empty for the built-in ones; kernel_dir()
  /// when the context was made.
  const std::string& kernel_folder() const { return kernel_folder_; }
  /// Makes program() read the kernels from `folder` from now on ("": the built-in ones).
  void set_kernel_folder(const std::string& folder) { kernel_folder_ = folder; }

  /// A device buffer for `bytes` bytes, checked against CL_DEVICE_MAX_MEM_ALLOC_SIZE and,
  /// with every buffer of this context still alive, against CL_DEVICE_GLOBAL_MEM_SIZE: past
  /// either it throws Error naming the buffer (`what`) and the sizes, before the driver is
  /// asked (drivers differ in how they fail: an error code, a later CL_OUT_OF_RESOURCES, or,
  /// PoCL, an abort). Zero-byte requests get a 16-byte buffer.
  cl::Buffer buffer(cl_mem_flags flags, size_t bytes, const std::string& what);
  /// A buffer over `bytes` (> 0) bytes of host memory (CL_MEM_USE_HOST_PTR), checked and
  /// counted as buffer() is: where the device works in host memory (info().host_memory())
  /// the kernels read and write it in place; elsewhere the driver may keep a copy, so map the
  /// buffer before reading what a kernel wrote. The memory must outlive the buffer.
  cl::Buffer wrap(cl_mem_flags flags, void* host, size_t bytes, const std::string& what);
  /// Writes bytes from host memory into a buffer and waits (blocking, so the host memory may
  /// go away at once, also when an error unwinds the caller).
  void write(const cl::Buffer& buffer, const void* data, size_t bytes);
  /// A buffer() holding a copy of host data; counted in upload_counts() under `what`.
  cl::Buffer upload(cl_mem_flags flags, const void* data, size_t bytes, const std::string& what);
  /// Read-only host data the kernels read many times (the scene's arrays): on a CPU device a
  /// buffer over the host memory itself (wrap), which must then stay unchanged while the buffer
  /// is used and outlive it; elsewhere, and for no bytes, upload(). Counted as upload() is.
  cl::Buffer share(const void* data, size_t bytes, const std::string& what);
  /// How many times upload() made each buffer ("TLAS nodes", "camera", ...) in this context:
  /// what a scene edit cost the device.
  const std::map<std::string, size_t>& upload_counts() const { return upload_counts_; }
  /// Bytes in this context's live buffers (released buffers are subtracted by the driver's
  /// destructor callback).
  size_t live_bytes() const { return *live_bytes_; }

  /// Runs f, converting cl::Error into clrt::Error naming the device and the call.
  template <typename F>
  auto guard(const char* what, F&& f) -> decltype(f()) {
    try {
      return f();
    } catch (const cl::Error& e) {
      throw_cl(what, e.err());
    }
  }
  [[noreturn]] void throw_cl(const std::string& what, cl_int code) const;

  /// Milliseconds a finished kernel ran: the span of its event's profiling timestamps, or
  /// `host_ms` (the host clock around its enqueue and finish) where the device cannot be
  /// trusted: profiling unavailable, or timestamps that read 0, run backwards (queued, submit,
  /// start, end out of order) or span more than the host saw. The first such event switches
  /// this context to the host clock for good, so one run's times are all of one clock, and
  /// sets kernel_clock_note().
  double kernel_ms(const cl::Event& finished, double host_ms);
  /// Empty while the device's profiling times the kernels; else one line saying that the host
  /// clock does and why, e.g. "kernel time from the host clock: the device's profiling
  /// timestamps read 0".
  const std::string& kernel_clock_note() const { return clock_note_; }

 private:
  cl::Buffer make_buffer(cl_mem_flags flags, size_t bytes, const std::string& what, void* host);

  ClDeviceInfo info_;
  std::string why_ = "as asked";
  cl::Device device_;
  cl::Context context_;
  cl::CommandQueue queue_;
  std::string kernel_folder_;
  std::map<std::string, cl::Program> programs_;
  double last_build_ms_ = 0;
  std::string clock_note_;
  std::map<std::string, size_t> upload_counts_;
  /// Shared with the destructor callbacks, which may run after this object is gone.
  std::shared_ptr<std::atomic<size_t>> live_bytes_ = std::make_shared<std::atomic<size_t>>(0);
};

/// The folder to read the kernel sources from instead of the built-in copies: $CLRT_KERNEL_DIR
/// (kernel development), else empty (the built-in kernels; no folder is read).
std::string kernel_dir();

}  // namespace clrt
