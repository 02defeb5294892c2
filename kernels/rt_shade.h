/// Shading, shared by the host renderer and the render kernels (float only): the surface
/// point of a hit, Lambert from point and directional lights with one shadow ray per light
/// (origin offset by rt_offset.h), Whitted mirror reflection, sky on a miss, bilinear sRGB
/// textures. Ray slot i is pixel i; each slot carries a weight (rgb, active) that reflection
/// multiplies. Compile-time switches leave out what a scene does not use:
///   RT_NORMALS  interpolated vertex normals     RT_TEXTURES  diffuse textures
///   RT_MIRROR   reflection rays
/// (the host compiles all of them in; materials without the feature skip it at run time).
#ifndef RT_SHADE_H
#define RT_SHADE_H
#include "rt_offset.h"
#include "rt_types.h"

/// Arrays the shading reads, besides the trace arrays.
typedef struct RtShadeView {
  RT_GLOBAL const RtTriangle* tris;        /* triangle array (vertices, leaf order) */
  RT_GLOBAL const RtInstance* instances;   /* instance array (object_from_world, TLAS order) */
  RT_GLOBAL const float* world_from_object; /* 12 floats per instance slot */
  RT_GLOBAL const RtTriAttrib* attribs;    /* per triangle slot (RT_NORMALS / RT_TEXTURES) */
  RT_GLOBAL const RtMaterial* materials;   /* per instance slot */
  RT_GLOBAL const RtLight* lights;         /* light_count lights */
  RT_GLOBAL const uint* texels;            /* RGBA8 sRGB texels of all textures */
} RtShadeView;

typedef struct RtV3 {
  float x, y, z;
} RtV3;

RT_FN RtV3 rt_v3(float x, float y, float z) {
  RtV3 v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
RT_FN float rt_dot3(RtV3 a, RtV3 b) { return a.x * b.x + a.y * b.y + a.z * b.z; }
RT_FN RtV3 rt_scale3(RtV3 a, float s) { return rt_v3(a.x * s, a.y * s, a.z * s); }
/// A ray leaving the (offset) surface point o along d over [0, tmax].
RT_FN RtRay rt_leaving_ray(RtV3 o, RtV3 d, float tmax) {
  RtRay r;
  r.o_x = o.x;
  r.o_y = o.y;
  r.o_z = o.z;
  r.tmin = 0.0f;
  r.d_x = d.x;
  r.d_y = d.y;
  r.d_z = d.z;
  r.tmax = tmax;
  return r;
}
RT_FN RtV3 rt_norm3(RtV3 a) {
  float l = RT_SQRTF(rt_dot3(a, a));
  return l > 0.0f ? rt_scale3(a, 1.0f / l) : a;
}

/// Object-space normal to world space: transpose(object_from_world) n (normals are covectors).
RT_FN RtV3 rt_normal_to_world(RT_GLOBAL const RtInstance* in, RtV3 n) {
  return rt_norm3(rt_v3(in->ofw0_x * n.x + in->ofw1_x * n.y + in->ofw2_x * n.z,
                        in->ofw0_y * n.x + in->ofw1_y * n.y + in->ofw2_y * n.z,
                        in->ofw0_z * n.x + in->ofw1_z * n.y + in->ofw2_z * n.z));
}

RT_FN float rt_srgb_to_linear(float c) {
  return c <= 0.04045f ? c / 12.92f : RT_POWF((c + 0.055f) / 1.055f, 2.4f);
}

#ifdef RT_TEXTURES
/// Texel (x, y) of a material's texture (wrapping), linearised.
RT_FN RtV3 rt_texel(RT_GLOBAL const uint* texels, RT_GLOBAL const RtMaterial* m, int x, int y) {
  int w = (int)m->tex_width, h = (int)m->tex_height;
  x %= w;
  y %= h;
  if (x < 0) x += w;
  if (y < 0) y += h;
  uint t = texels[m->texture + (uint)(y * w + x)];
  return rt_v3(rt_srgb_to_linear((float)(t & 255u) / 255.0f), rt_srgb_to_linear((float)((t >> 8) & 255u) / 255.0f),
               rt_srgb_to_linear((float)((t >> 16) & 255u) / 255.0f));
}

/// Bilinear lookup at (u, v), v = 0 at the bottom of the image (OBJ convention), filtered in
/// linear space.
RT_FN RtV3 rt_sample_texture(RT_GLOBAL const uint* texels, RT_GLOBAL const RtMaterial* m, float u, float v) {
  float x = u * (float)m->tex_width - 0.5f, y = (1.0f - v) * (float)m->tex_height - 0.5f;
  float fx = RT_FLOORF(x), fy = RT_FLOORF(y);
  float ax = x - fx, ay = y - fy;
  int ix = (int)fx, iy = (int)fy;
  RtV3 c00 = rt_texel(texels, m, ix, iy), c10 = rt_texel(texels, m, ix + 1, iy);
  RtV3 c01 = rt_texel(texels, m, ix, iy + 1), c11 = rt_texel(texels, m, ix + 1, iy + 1);
  return rt_v3((c00.x * (1 - ax) + c10.x * ax) * (1 - ay) + (c01.x * (1 - ax) + c11.x * ax) * ay,
               (c00.y * (1 - ax) + c10.y * ax) * (1 - ay) + (c01.y * (1 - ax) + c11.y * ax) * ay,
               (c00.z * (1 - ax) + c10.z * ax) * (1 - ay) + (c01.z * (1 - ax) + c11.z * ax) * ay);
}
#endif

/// Slot of pixel slot i's shadow ray to light l: light by light (all of light 0's, then light
/// 1's), so that consecutive shadow rays go to one light and the host walks them as packets.
RT_FN uint rt_shadow_slot(const RtShade* sh, uint i, uint l) { return l * sh->pixel_count + i; }

/// Shades ray slot i after its closest hit: adds ambient (or sky) light times the slot's
/// weight to accum[pixel], writes one shadow ray per light with its potential contribution
/// (shadow_w[4 k] = rgb, active, k = rt_shadow_slot(i, l)), and for mirrors the reflection ray in rays[i] with
/// the weight for the next bounce; otherwise deactivates the slot.
RT_FN void rt_shade_slot(uint i, RtShadeView v, const RtShade* sh, int last_bounce, RT_GLOBAL RtRay* rays,
                         RT_GLOBAL const RtHit* hits, RT_GLOBAL float* weight, RT_GLOBAL float* accum,
                         RT_GLOBAL RtRay* shadow, RT_GLOBAL float* shadow_w) {
  uint L = sh->light_count;
  for (uint l = 0; l < L; ++l) {
    shadow_w[4 * rt_shadow_slot(sh, i, l) + 3] = 0.0f;
    shadow[rt_shadow_slot(sh, i, l)].tmin = INFINITY; /* an invalid ray: traced as a miss at no cost */
  }
  if (weight[4 * i + 3] == 0.0f) return;
  RtRay ray = rays[i];
  RtHit hit = hits[i];
  RtV3 w = rt_v3(weight[4 * i], weight[4 * i + 1], weight[4 * i + 2]);
  RtV3 dn = rt_norm3(rt_v3(ray.d_x, ray.d_y, ray.d_z));
  if (hit.instance_id == RT_INVALID) {
    float k = 0.5f * (dn.y + 1.0f);
    accum[4 * i] += w.x * (sh->sky_bottom_r * (1.0f - k) + sh->sky_top_r * k);
    accum[4 * i + 1] += w.y * (sh->sky_bottom_g * (1.0f - k) + sh->sky_top_g * k);
    accum[4 * i + 2] += w.z * (sh->sky_bottom_b * (1.0f - k) + sh->sky_top_b * k);
    weight[4 * i + 3] = 0.0f;
    rays[i].tmin = INFINITY;
    return;
  }
  RT_GLOBAL const RtTriangle* tri = v.tris + hit.tri_index;
  RT_GLOBAL const RtInstance* in = v.instances + hit.instance_slot;
  RT_GLOBAL const float* m = v.world_from_object + 12 * hit.instance_slot;
  RT_GLOBAL const RtMaterial* mat = v.materials + hit.instance_slot;
  float b0 = 1.0f - hit.u - hit.v;
  RtV3 po = rt_v3(b0 * tri->v0_x + hit.u * tri->v1_x + hit.v * tri->v2_x,
                  b0 * tri->v0_y + hit.u * tri->v1_y + hit.v * tri->v2_y,
                  b0 * tri->v0_z + hit.u * tri->v1_z + hit.v * tri->v2_z);
  RtV3 p = rt_v3(m[0] * po.x + m[1] * po.y + m[2] * po.z + m[3], m[4] * po.x + m[5] * po.y + m[6] * po.z + m[7],
                 m[8] * po.x + m[9] * po.y + m[10] * po.z + m[11]);
  RtV3 e1 = rt_v3(tri->v1_x - tri->v0_x, tri->v1_y - tri->v0_y, tri->v1_z - tri->v0_z);
  RtV3 e2 = rt_v3(tri->v2_x - tri->v0_x, tri->v2_y - tri->v0_y, tri->v2_z - tri->v0_z);
  RtV3 ng = rt_normal_to_world(in, rt_v3(e1.y * e2.z - e1.z * e2.y, e1.z * e2.x - e1.x * e2.z, e1.x * e2.y - e1.y * e2.x));
  if (rt_dot3(ng, dn) > 0.0f) ng = rt_scale3(ng, -1.0f);
  RtV3 ns = ng;
  /* The attribute array exists only when some mesh has normals or texture coordinates, so it
     is indexed only under a material that has them. */
#ifdef RT_NORMALS
  if (mat->flags & RT_MATERIAL_NORMALS) {
    RT_GLOBAL const RtTriAttrib* at = v.attribs + hit.tri_index;
    RtV3 n = rt_v3(b0 * at->n0_x + hit.u * at->n1_x + hit.v * at->n2_x, b0 * at->n0_y + hit.u * at->n1_y + hit.v * at->n2_y,
                   b0 * at->n0_z + hit.u * at->n1_z + hit.v * at->n2_z);
    if (rt_dot3(n, n) > 0.0f) {
      ns = rt_normal_to_world(in, n);
      if (rt_dot3(ns, ng) < 0.0f) ns = rt_scale3(ns, -1.0f);
    }
  }
#endif
  float keep = 1.0f - mat->mirror;
  RtV3 albedo = rt_v3(mat->r * keep, mat->g * keep, mat->b * keep);
#ifdef RT_TEXTURES
  if (mat->texture != RT_INVALID) {
    RT_GLOBAL const RtTriAttrib* at = v.attribs + hit.tri_index;
    float tu = b0 * at->uv0_u + hit.u * at->uv1_u + hit.v * at->uv2_u;
    float tv = b0 * at->uv0_v + hit.u * at->uv1_v + hit.v * at->uv2_v;
    RtV3 t = rt_sample_texture(v.texels, mat, tu, tv);
    albedo = rt_v3(albedo.x * t.x, albedo.y * t.y, albedo.z * t.z);
  }
#endif
  accum[4 * i] += w.x * albedo.x * sh->ambient;
  accum[4 * i + 1] += w.y * albedo.y * sh->ambient;
  accum[4 * i + 2] += w.z * albedo.z * sh->ambient;
  RtV3 o = rt_v3(rt_offset_component(p.x, ng.x), rt_offset_component(p.y, ng.y), rt_offset_component(p.z, ng.z));
  for (uint l = 0; l < L; ++l) {
    RT_GLOBAL const RtLight* lt = v.lights + l;
    RtV3 to_l = lt->type == 0u ? rt_v3(lt->x - o.x, lt->y - o.y, lt->z - o.z) : rt_v3(-lt->x, -lt->y, -lt->z);
    float dist2 = lt->type == 0u ? rt_dot3(to_l, to_l) : 1.0f;
    float ndl = rt_dot3(ns, rt_norm3(to_l));
    if (!(ndl > 0.0f) || rt_dot3(ng, to_l) <= 0.0f) continue;
    uint k = rt_shadow_slot(sh, i, l);
    shadow[k] = rt_leaving_ray(o, to_l, lt->type == 0u ? 1.0f - 1e-4f : INFINITY);
    float f = ndl / dist2;
    shadow_w[4 * k] = w.x * albedo.x * lt->r * f;
    shadow_w[4 * k + 1] = w.y * albedo.y * lt->g * f;
    shadow_w[4 * k + 2] = w.z * albedo.z * lt->b * f;
    shadow_w[4 * k + 3] = 1.0f;
  }
  weight[4 * i + 3] = 0.0f;
  rays[i].tmin = INFINITY;
#ifdef RT_MIRROR
  if (mat->mirror > 0.0f && !last_bounce) {
    float dd = rt_dot3(dn, ns);
    RtV3 r = rt_v3(dn.x - 2.0f * dd * ns.x, dn.y - 2.0f * dd * ns.y, dn.z - 2.0f * dd * ns.z);
    if (rt_dot3(r, ng) <= 0.0f) {
      dd = rt_dot3(dn, ng);
      r = rt_v3(dn.x - 2.0f * dd * ng.x, dn.y - 2.0f * dd * ng.y, dn.z - 2.0f * dd * ng.z);
    }
    rays[i] = rt_leaving_ray(o, r, INFINITY);
    weight[4 * i] = w.x * mat->mirror;
    weight[4 * i + 1] = w.y * mat->mirror;
    weight[4 * i + 2] = w.z * mat->mirror;
    weight[4 * i + 3] = 1.0f;
  }
#else
  (void)last_bounce;
#endif
}

/// Adds the contributions of the unoccluded shadow rays of slot i to its pixel.
RT_FN void rt_accumulate_slot(uint i, const RtShade* sh, RT_GLOBAL const uchar_t* occluded,
                              RT_GLOBAL const float* shadow_w, RT_GLOBAL float* accum) {
  for (uint l = 0; l < sh->light_count; ++l) {
    uint k = rt_shadow_slot(sh, i, l);
    if (shadow_w[4 * k + 3] == 0.0f || occluded[k]) continue;
    accum[4 * i] += shadow_w[4 * k];
    accum[4 * i + 1] += shadow_w[4 * k + 1];
    accum[4 * i + 2] += shadow_w[4 * k + 2];
  }
}

/// Clears slot i's sample sum before a sample's first bounce.
RT_FN void rt_zero_sample(uint i, RT_GLOBAL float* sample_sum) {
  sample_sum[4 * i] = 0.0f;
  sample_sum[4 * i + 1] = 0.0f;
  sample_sum[4 * i + 2] = 0.0f;
  sample_sum[4 * i + 3] = 0.0f;
}

/// Adds slot i's finished sample to its pixel. The image is the sum of its samples in sample
/// order, scaled by 1/spp once at the end: a render of samples [0, N) then equals, bit for bit,
/// the one-sample renders of samples 0 .. N-1 summed in that order and scaled alike.
RT_FN void rt_add_sample(uint i, RT_GLOBAL const float* sample_sum, RT_GLOBAL float* image) {
  image[4 * i] += sample_sum[4 * i];
  image[4 * i + 1] += sample_sum[4 * i + 1];
  image[4 * i + 2] += sample_sum[4 * i + 2];
}

#endif
