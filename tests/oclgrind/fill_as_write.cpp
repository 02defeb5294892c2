/// Preloaded ahead of Oclgrind's runtime by tests/oclgrind/check.sh: clEnqueueFillBuffer
/// becomes a blocking clEnqueueWriteBuffer of the same bytes. Oclgrind 21.10's
/// uninitialised-value plugin marks memory initialised on host writes but not on fills, so
/// without this every buffer the renderer clears with a fill (the image accumulator, the ray
/// counters) would be reported as uninitialised when a kernel adds to it.
#define CL_TARGET_OPENCL_VERSION 120
#include <CL/cl.h>

#include <cstring>
#include <vector>

extern "C" CL_API_ENTRY cl_int CL_API_CALL clEnqueueFillBuffer(cl_command_queue queue, cl_mem buffer,
                                                               const void* pattern, size_t pattern_size,
                                                               size_t offset, size_t size, cl_uint wait_count,
                                                               const cl_event* wait_list, cl_event* event) {
  if (!pattern || pattern_size == 0 || size % pattern_size != 0) return CL_INVALID_VALUE;
  std::vector<unsigned char> bytes(size);
  for (size_t i = 0; i < size; i += pattern_size) std::memcpy(bytes.data() + i, pattern, pattern_size);
  // Resolves to the next definition in the preload order: Oclgrind's.
  return clEnqueueWriteBuffer(queue, buffer, CL_TRUE, offset, size, bytes.data(), wait_count, wait_list,
                              event);
}
