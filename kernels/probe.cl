/// Layout probe: writes the device compiler's size of every shared struct and offset of
/// every field, in the order of RT_LAYOUT, so the host can compare them with its own.
#include "rt_types.h"

#define RT_PROBE_SIZE(T, size) out[n++] = (uint)sizeof(T);
#define RT_PROBE_OFFSET(T, f, off)                                             \
  {                                                                            \
    T probe_;                                                                  \
    out[n++] = (uint)((__private char*)&probe_.f - (__private char*)&probe_);  \
  }

__kernel void rt_probe_layout(__global uint* out) {
  if (get_global_id(0) != 0) return;
  uint n = 0;
  RT_LAYOUT(RT_PROBE_OFFSET, RT_PROBE_SIZE)
}
