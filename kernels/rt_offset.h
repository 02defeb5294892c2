/// Offsetting a ray origin off a surface: Waechter & Binder, "A Fast and Robust Method for
/// Avoiding Self-Intersection", Ray Tracing Gems ch. 6 (2019). The point moves along the
/// geometric normal by a number of float ulps that grows with its magnitude (and by a small
/// absolute amount near the origin), so a ray leaving the surface with tmin = 0 does not hit
/// its own triangle at any scale. Float only (device and host shading).
#ifndef RT_OFFSET_H
#define RT_OFFSET_H
#include "rt_common.h"

#define RT_OFFSET_ORIGIN (1.0f / 32.0f)
#define RT_OFFSET_FLOAT_SCALE (1.0f / 65536.0f)
#define RT_OFFSET_INT_SCALE 256.0f

RT_FN float rt_offset_component(float p, float n) {
  int of_i = (int)(RT_OFFSET_INT_SCALE * n);
  float p_i = RT_AS_FLOAT(RT_AS_INT(p) + ((p < 0.0f) ? -of_i : of_i));
  float a = p < 0.0f ? -p : p;
  return a < RT_OFFSET_ORIGIN ? p + RT_OFFSET_FLOAT_SCALE * n : p_i;
}

#endif
