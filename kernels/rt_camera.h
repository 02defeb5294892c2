/// Primary ray generation, shared by the host renderer and the device kernels. Sample 0 goes
/// through the pixel centre; sample s >= 1 through the point s of the R2 sequence (Roberts 2018,
/// the plastic number's additive recurrence, in 32-bit fixed point), rotated per pixel by a
/// counter-based hash of (pixel, seed) (Cranley-Patterson rotation). A sample's position does
/// not depend on how many samples the render takes, so the samples of a render of N are those
/// of N renders of one sample each (clrt view accumulates them), and reruns give identical
/// images; the pixel is x + width y in the whole image, so a tile rendered alone gets the same
/// samples.
#ifndef RT_CAMERA_H
#define RT_CAMERA_H
#include "rt_types.h"

/// PCG-style integer hash (O'Neill, PCG; the "pcg_hash" variant of Jarzynski & Olano 2020).
RT_FN uint rt_hash(uint v) {
  uint state = v * 747796405u + 2891336453u;
  uint word = ((state >> ((state >> 28u) + 4u)) ^ state) * 277803737u;
  return (word >> 22u) ^ word;
}

/// Uniform float in [0, 1) from a hash value (24 significant bits).
RT_FN float rt_unit(uint h) { return (float)(h >> 8) * (1.0f / 16777216.0f); }

/// Camera ray through pixel (x, y) for sample s; tmin 0, tmax +inf.
RT_FN RtRay rt_camera_ray(const RtCamera* cam, uint x, uint y, uint s, uint seed) {
  float jx = 0.5f, jy = 0.5f;
  if (s > 0) {
    /* R2: (s a1, s a2) mod 1 with a1 = 1/g, a2 = 1/g^2, g^3 = g + 1; as 32-bit fractions the
       recurrence is exact and wraps for free. */
    uint h = rt_hash(rt_hash(x + cam->width * y) ^ seed);
    jx = rt_unit(h + s * 3242174889u);
    jy = rt_unit(rt_hash(h) + s * 2447445414u);
  }
  float sx = (2.0f * ((float)x + jx) / (float)cam->width - 1.0f) * cam->tan_half_fov * cam->aspect;
  float sy = (1.0f - 2.0f * ((float)y + jy) / (float)cam->height) * cam->tan_half_fov;
  RtRay r;
  r.o_x = cam->eye_x;
  r.o_y = cam->eye_y;
  r.o_z = cam->eye_z;
  r.tmin = 0.0f;
  r.d_x = cam->fwd_x + sx * cam->right_x + sy * cam->up_x;
  r.d_y = cam->fwd_y + sx * cam->right_y + sy * cam->up_y;
  r.d_z = cam->fwd_z + sx * cam->right_z + sy * cam->up_z;
  r.tmax = INFINITY;
  return r;
}

#endif
