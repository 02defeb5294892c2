/// Primary ray generation, shared by the host renderer and the device kernels: pixel centres
/// for one sample per pixel, otherwise stratified jitter on a k x k grid (k = ceil(sqrt(spp)))
/// from a counter-based hash of (pixel, sample, seed), so reruns give identical images; the pixel is
/// x + width y in the whole image, so a tile rendered alone gets the same samples.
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

/// Camera ray through pixel (x, y) for sample s of spp; tmin 0, tmax +inf.
RT_FN RtRay rt_camera_ray(const RtCamera* cam, uint x, uint y, uint s, uint spp, uint seed) {
  float jx = 0.5f, jy = 0.5f;
  if (spp > 1) {
    /* k x k strata; sample s takes cell (offset + s (k + 1)) mod k^2 with a per-pixel offset:
       k + 1 is coprime to k^2, so a square spp covers every cell once, and any other spp
       picks cells spread over the pixel without favouring any (unbiased). */
    uint k = 1;
    while (k * k < spp) k++;
    uint h = rt_hash(rt_hash(x + cam->width * y) ^ seed);
    uint c = (h + s * (k + 1)) % (k * k);
    uint hj = rt_hash(h ^ (s * 0x9E3779B9u));
    jx = ((float)(c % k) + rt_unit(hj)) / (float)k;
    jy = ((float)(c / k) + rt_unit(rt_hash(hj))) / (float)k;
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
