/// Render kernels: camera rays, shading and shadow accumulation on the device, around the
/// trace kernels of trace.cl (included, so one program holds a whole render variant).
/// Variants: those of trace.cl plus RT_NORMALS, RT_TEXTURES, RT_MIRROR (see rt_shade.h).
#include "trace.cl"
#include "rt_camera.h"
#include "rt_shade.h"

/// Camera ray of sample `sample` for every pixel of a tile (first_x, first_y, tile_width wide,
/// pixel_count pixels; the whole image when it is one tile); all slots active with weight w,
/// and the slot's sample sum zeroed.
__kernel void rt_camera_kernel(__global const RtCamera* camera, uint sample, uint seed, __global RtRay* rays,
                               __global float* weight, __global float* sample_sum, float w, uint first_x,
                               uint first_y, uint tile_width, uint pixel_count) {
  uint i = (uint)get_global_id(0);
  RtCamera cam = camera[0];
  if (i >= pixel_count) return;
  rays[i] = rt_camera_ray(&cam, first_x + i % tile_width, first_y + i / tile_width, sample, seed);
  weight[4 * i] = w;
  weight[4 * i + 1] = w;
  weight[4 * i + 2] = w;
  weight[4 * i + 3] = 1.0f;
  rt_zero_sample(i, sample_sum);
}

/// rt_add_sample for every slot, after the last bounce of a sample.
__kernel void rt_add_sample_kernel(__global const float* sample_sum, __global float* image, uint pixel_count) {
  uint i = (uint)get_global_id(0);
  if (i >= pixel_count) return;
  rt_add_sample(i, sample_sum, image);
}

/// rt_shade_slot for every slot; counters[0] += shadow rays, counters[1] += reflection rays.
__kernel void rt_shade_kernel(__global const RtTriangle* tris, __global const RtInstance* instances,
                              __global const float* world_from_object, __global const RtTriAttrib* attribs,
                              __global const RtMaterial* materials, __global const RtLight* lights,
                              __global const uint* texels, __global const RtShade* shade, int last_bounce,
                              __global RtRay* rays, __global const RtHit* hits, __global float* weight,
                              __global float* accum, __global RtRay* shadow, __global float* shadow_w,
                              __global uint* counters) {
  uint i = (uint)get_global_id(0);
  RtShade sh = shade[0];
  if (i >= sh.pixel_count) return;
  RtShadeView v;
  v.tris = tris;
  v.instances = instances;
  v.world_from_object = world_from_object;
  v.attribs = attribs;
  v.materials = materials;
  v.lights = lights;
  v.texels = texels;
  rt_shade_slot(i, v, &sh, last_bounce, rays, hits, weight, accum, shadow, shadow_w);
  /* Statistics: shadow rays and reflection rays this slot emitted. */
  uint emitted = 0;
  for (uint l = 0; l < sh.light_count; ++l) emitted += shadow_w[4 * rt_shadow_slot(&sh, i, l) + 3] != 0.0f ? 1u : 0u;
  if (emitted) atomic_add(counters, emitted);
  if (weight[4 * i + 3] != 0.0f) atomic_inc(counters + 1);
}

/// rt_accumulate_slot for every slot.
__kernel void rt_accumulate_kernel(__global const RtShade* shade, __global const uchar* occluded,
                                   __global const float* shadow_w, __global float* accum) {
  uint i = (uint)get_global_id(0);
  RtShade sh = shade[0];
  if (i >= sh.pixel_count) return;
  rt_accumulate_slot(i, &sh, occluded, shadow_w, accum);
}
