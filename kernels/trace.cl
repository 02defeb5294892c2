/// Trace kernels: load a ray, run the shared traversal, store the hit. Variants by -D:
///   RT_SINGLE     one identity instance of one mesh: the BLAS walk alone, no transform
///   RT_OCCLUSION  also build the any-hit kernel (scenes with lights, occlusion queries)
///   RT_WIDE       the wide layout: 8-wide nodes and 4-triangle packets (rt_trace_wide.h);
///                 the node and leaf arguments are then RtWideNode and RtTriPacket arrays
///   RT_QUANT      with RT_WIDE: the compressed layout, RtQuantNode arrays in place of RtWideNode
///   RT_GPU        the walks shaped for GPUs: in the wide and compressed layouts rt_trace_gpu.h
///                 (scalar child tests, a stack of one 5-byte entry per tree level), in the
///                 binary layout a stack of nodes alone (rt_walk_pop tests a popped box again)
///   RT_PACKETS    with RT_WIDE (not RT_QUANT): also the packet kernels, one work-item per
///                 RT_PKW consecutive rays walking as a packet (rt_trace_packet.h), for CPU
///                 devices, whose compilers turn the lanes into vector registers
///   RT_MASKS      instance and ray masks (RT_SEES): every kernel takes three more arguments,
///                 the instance masks by slot, the rays' masks (or null) and the mask of rays
///                 without one
///   RT_ALL        the all-hits kernel (rt_all_kernel): counts, and the hits where there is room
#include "rt_types.h"
#if RT_PKW != RT_PKW_CL
#error "the packet kernels are built for RT_PKW_CL lanes"
#endif

#define RT_REAL float
#define RT_REAL_IS_FLOAT 1
#define RT_REAL_INF INFINITY
#define RT_REAL_EPS (FLT_EPSILON * 0.5f)
#define RT_ABS fabs
#define RT_ISFINITE isfinite
#define RT_ISNAN isnan
#include "rt_trace.h"

#ifdef RT_WIDE
#include "rt_trace_wide.h"
#ifdef RT_PACKETS
#include "rt_trace_packet.h"
#endif
#ifdef RT_QUANT
typedef RtQuantNode RtNodeT;
#else
typedef RtWideNode RtNodeT;
#endif
typedef RtTriPacket RtLeafT;
typedef RtWideView RtViewT;
#define RT_QUERY_SINGLE rt_wide_query_single
#define RT_QUERY_TLAS rt_wide_query_tlas
#define RT_QUERY_ALL rt_wide_query_all
#else
typedef RtNode RtNodeT;
typedef RtTriangle RtLeafT;
typedef RtSceneView RtViewT;
#define RT_QUERY_SINGLE rt_query_single
#define RT_QUERY_TLAS rt_query_tlas
#define RT_QUERY_ALL rt_query_all
#endif

#ifdef RT_SINGLE
#define RT_SINGLE_SCENE 1
#else
#define RT_SINGLE_SCENE 0
#endif

/* The mask arguments every kernel takes with RT_MASKS, and how work-item i's view gets them. */
#ifdef RT_MASKS
#define RT_MASK_PARAMS , __global const uint *masks, __global const uint *ray_masks, uint ray_mask
#define RT_MASK_SET(s, i) ((s).masks = masks, (s).ray_mask = ray_masks ? ray_masks[i] : ray_mask)
#else
#define RT_MASK_PARAMS
#define RT_MASK_SET(s, i) ((s).masks = 0, (s).ray_mask = 0xFFFFFFFFu)
#endif

/// Runs the variant's query for one ray.
RT_FN int rt_query(RtViewT s, RtRay r, RtHitR* h, int any) {
  *h = rt_hit_init(r.tmax);
  RtVec o = rt_vec(r.o_x, r.o_y, r.o_z);
  RtVec d = rt_vec(r.d_x, r.d_y, r.d_z);
#ifdef RT_SINGLE
  return RT_QUERY_SINGLE(s, o, d, r.tmin, h, any);
#else
  return RT_QUERY_TLAS(s, o, d, r.tmin, h, any);
#endif
}

RT_FN RtViewT rt_view(__global const RtNodeT* nodes, __global const RtLeafT* leaves,
                      __global const RtNodeT* tlas, __global const RtInstance* instances,
                      uint tlas_root) {
  RtViewT s;
  s.nodes = nodes;
#ifdef RT_WIDE
  s.packets = leaves;
#else
  s.tris = leaves;
#endif
  s.tlas = tlas;
  s.instances = instances;
  s.tlas_root = tlas_root;
  s.masks = 0;
  s.ray_mask = 0xFFFFFFFFu;
  return s;
}

/// Closest hit of rays[i] into hits[i]; a miss is t = +inf with both ids RT_INVALID.
__kernel void rt_closest_kernel(__global const RtNodeT* nodes, __global const RtLeafT* leaves,
                                __global const RtNodeT* tlas, __global const RtInstance* instances,
                                uint tlas_root, __global const RtRay* rays, __global RtHit* hits,
                                uint ray_count RT_MASK_PARAMS) {
  uint i = (uint)get_global_id(0);
  if (i >= ray_count) return;
  RtViewT s = rt_view(nodes, leaves, tlas, instances, tlas_root);
  RT_MASK_SET(s, i);
  RtHitR h;
  RtHit out;
  if (rt_query(s, rays[i], &h, 0)) {
    out.t = h.t;
    out.u = h.u;
    out.v = h.v;
    out.instance_id = h.instance_id;
    out.prim_id = h.prim_id;
  } else {
    out.t = INFINITY;
    out.u = 0.0f;
    out.v = 0.0f;
    out.instance_id = RT_INVALID;
    out.prim_id = RT_INVALID;
  }
  out.steps = h.steps;
  out.tri_index = h.tri_index;
  out.instance_slot = h.instance_slot;
  hits[i] = out;
}

#ifdef RT_OCCLUSION
/// Any hit of rays[i] within (tmin, tmax): occluded[i] = 1, else 0.
__kernel void rt_occluded_kernel(__global const RtNodeT* nodes, __global const RtLeafT* leaves,
                                 __global const RtNodeT* tlas, __global const RtInstance* instances,
                                 uint tlas_root, __global const RtRay* rays,
                                 __global uchar* occluded, uint ray_count RT_MASK_PARAMS) {
  uint i = (uint)get_global_id(0);
  if (i >= ray_count) return;
  RtViewT s = rt_view(nodes, leaves, tlas, instances, tlas_root);
  RT_MASK_SET(s, i);
  RtHitR h;
  occluded[i] = (uchar)(rt_query(s, rays[i], &h, 1) ? 1 : 0);
}
#endif

#ifdef RT_PACKETS
/// The packet of work-item i (rays[RT_PKW i ..]) through rt_pk_trace: hit records or occlusion.
RT_FN void rt_pk_item(RtViewT s, __global const RtRay* rays, uint ray_count, __global RtHit* hits,
                      __global uchar* occluded, int any) {
  uint first = (uint)get_global_id(0) * RT_PKW;
  if (first >= ray_count) return;
#ifdef RT_SINGLE
  const int single = 1;
#else
  const int single = 0;
#endif
  rt_pk_trace(s, single, rays + first, min((uint)RT_PKW, ray_count - first), any ? 0 : hits + first,
              any ? occluded + first : 0, any);
}

/// Closest hits of rays[RT_PKW i ..] as one packet: the single-ray kernel's hit records bit
/// for bit.
__kernel void rt_closest_packets_kernel(__global const RtNodeT* nodes, __global const RtLeafT* leaves,
                                        __global const RtNodeT* tlas, __global const RtInstance* instances,
                                        uint tlas_root, __global const RtRay* rays, __global RtHit* hits,
                                        uint ray_count RT_MASK_PARAMS) {
  RtViewT s = rt_view(nodes, leaves, tlas, instances, tlas_root);
  RT_MASK_SET(s, (uint)get_global_id(0) * RT_PKW);
  rt_pk_item(s, rays, ray_count, hits, 0, 0);
}

#ifdef RT_OCCLUSION
/// Occlusion of rays[RT_PKW i ..] as one packet.
__kernel void rt_occluded_packets_kernel(__global const RtNodeT* nodes, __global const RtLeafT* leaves,
                                         __global const RtNodeT* tlas, __global const RtInstance* instances,
                                         uint tlas_root, __global const RtRay* rays,
                                         __global uchar* occluded, uint ray_count RT_MASK_PARAMS) {
  RtViewT s = rt_view(nodes, leaves, tlas, instances, tlas_root);
  RT_MASK_SET(s, (uint)get_global_id(0) * RT_PKW);
  rt_pk_item(s, rays, ray_count, 0, occluded, 1);
}
#endif
#endif

#ifdef RT_ALL
/// Every hit of rays[i] with tmin < t < tmax: counts[i] = how many (an upper bound past the
/// room, rt_list_add), and the nearest, in order, into hits[first[i] .. first[i + 1]). With
/// first null there is no room: counts only.
__kernel void rt_all_kernel(__global const RtNodeT* nodes, __global const RtLeafT* leaves,
                            __global const RtNodeT* tlas, __global const RtInstance* instances,
                            uint tlas_root, __global const RtRay* rays, __global RtHit* hits,
                            uint ray_count, __global const uint* first, __global uint* counts RT_MASK_PARAMS) {
  uint i = (uint)get_global_id(0);
  if (i >= ray_count) return;
  RtViewT s = rt_view(nodes, leaves, tlas, instances, tlas_root);
  RT_MASK_SET(s, i);
  RtHitList l;
  l.out = first ? hits + first[i] : hits;
  l.cap = first ? first[i + 1] - first[i] : 0u;
  l.count = 0;
  RtRay r = rays[i];
  counts[i] = RT_QUERY_ALL(s, RT_SINGLE_SCENE, rt_vec(r.o_x, r.o_y, r.o_z), rt_vec(r.d_x, r.d_y, r.d_z), r.tmin,
                           r.tmax, &l);
}
#endif
