/// The one definition of every structure that crosses between host and device.
/// Rules: only float / uint fields, in 16-byte rows with explicit padding; each struct's size
/// and every field offset are listed in RT_LAYOUT below, which the host checks with
/// static_assert and the probe kernel (kernels/probe.cl) checks on the device.
#ifndef RT_TYPES_H
#define RT_TYPES_H
#include "rt_common.h"
#include "rt_simd.h"

/// BVH node, used for both the BLAS (over triangles) and the TLAS (over instances). 32 bytes.
/// Children of an inner node are stored as a pair: left_first and left_first + 1.
typedef struct RtNode {
  float min_x, min_y, min_z; /* box minimum */
  uint left_first;           /* inner: index of left child; leaf: first primitive */
  float max_x, max_y, max_z; /* box maximum */
  uint count;                /* leaf: number of primitives; inner: 0 */
} RtNode;

/// Lanes of the wide layout: children per RtWideNode, triangles per RtTriPacket.
#define RT_WIDTH 8
#define RT_PACKET 4
/// Rays of a packet of the packet walk (rt_trace_packet.h): RT_PKW_CL = 8 (float8 lanes) in
/// the kernels; on the host 16 where the compiler targets AVX-512 (one zmm register a vector:
/// 5-11% faster than 8 on camera rays, 1-8% on shadow rays, docs/performance.md), else 8.
#define RT_PKW_CL 8
#ifndef RT_PKW
#if !defined(RT_DEVICE) && defined(__AVX512F__)
#define RT_PKW 16
#else
#define RT_PKW RT_PKW_CL
#endif
#endif
/// Entries of the wide walk's stack: a visited node pushes at most RT_WIDTH - 1 children that
/// stay behind (the nearest is popped at once), and the wide tree is never deeper than the
/// binary tree it was collapsed from (RT_MAX_DEPTH), so this bounds the stack.
#define RT_WIDE_STACK ((RT_WIDTH - 1) * RT_MAX_DEPTH + 1)

/// A wide node's meta word per lane: bits 0-19 the lane's leaf size (0: an inner child; else a
/// leaf of this many packets or instances), bits 20-31 the node's front-to-back order. A ray
/// whose direction has x >= 0 is in octant q = (d.y < 0) + 2 (d.z < 0); bits 20 + 3q of lane r
/// name the slot of the child at rank r for it (children sorted by their box centres along the
/// octant's diagonal). A ray with x < 0 reads the opposite octant (q ^ 3) from the back: the
/// order along the reversed diagonal is the reverse. Set by the collapse and by refit.
#define RT_LEAF_BITS 20
#define RT_LEAF_MASK ((1u << RT_LEAF_BITS) - 1u)
#define RT_ORDER_SHIFT RT_LEAF_BITS

/// Wide BVH node (8 children, boxes in SoA rows so one slab test covers all of them), used for
/// both the BLAS (leaves over triangle packets) and the TLAS (leaves over instances). Empty
/// lanes have child RT_INVALID and the empty box (+inf, -inf), which no ray enters. 256 bytes.
typedef struct RtWideNode {
  rt_float8 min_x, min_y, min_z; /* child box minima */
  rt_float8 max_x, max_y, max_z; /* child box maxima */
  uint child[RT_WIDTH]; /* inner: node index; leaf: first packet (BLAS) or instance (TLAS) */
  uint meta[RT_WIDTH];  /* leaf size (RT_LEAF_MASK) and order row (above RT_ORDER_SHIFT) */
} RtWideNode;

/// Compressed wide node (Ylitie, Karras and Laine, "Efficient incoherent ray traversal on
/// GPUs through compressed wide BVHs", HPG 2017): the same children as the RtWideNode of the
/// same index, their boxes quantised to 8 bits per plane on a grid of power-of-two steps from
/// an origin, rounded outwards so the decoded box (o + step * q in float) contains the child's.
/// The box test reads the first 64 bytes only. 128 bytes.
typedef struct RtQuantNode {
  float o_x, o_y, o_z; /* grid origin (the node box's minimum) */
  uint exps;           /* biased float exponents of the x, y, z grid steps (bits 0-23); bits 24-31: lanes in use */
  uchar_t lo_x[RT_WIDTH], lo_y[RT_WIDTH], lo_z[RT_WIDTH]; /* quantised child box minima */
  uchar_t hi_x[RT_WIDTH], hi_y[RT_WIDTH], hi_z[RT_WIDTH]; /* quantised child box maxima */
  uint child[RT_WIDTH]; /* as RtWideNode.child */
  uint meta[RT_WIDTH];  /* as RtWideNode.meta */
} RtQuantNode;

/// Four triangles of one leaf, coordinates in SoA rows so the watertight test runs on all
/// lanes at once. Unused lanes are all-zero triangles (zero determinant: never hit). 176 bytes.
typedef struct RtTriPacket {
  rt_float4 v0[3]; /* vertex 0 per lane: x, y, z rows (indexed by axis: Woop's permutation) */
  rt_float4 v1[3]; /* vertex 1 per lane */
  rt_float4 v2[3]; /* vertex 2 per lane */
  uint prim_id[RT_PACKET];    /* index in the mesh as loaded; RT_INVALID in unused lanes */
  uint tri_index[RT_PACKET];  /* slot in the RtTriangle array (shading attributes) */
} RtTriPacket;

/// Triangle in leaf order, vertices in object space. 48 bytes.
typedef struct RtTriangle {
  float v0_x, v0_y, v0_z; /* vertex 0 */
  uint prim_id;           /* index of this triangle in the mesh as loaded (OBJ order) */
  float v1_x, v1_y, v1_z; /* vertex 1 */
  uint pad1;              /* unused, zero */
  float v2_x, v2_y, v2_z; /* vertex 2 */
  uint pad2;              /* unused, zero */
} RtTriangle;

/// Instance in TLAS leaf order: the object-from-world transform (3 rows of a 4x4 matrix whose
/// last row is 0 0 0 1) and where its BLAS lives in the shared node and triangle arrays. 64 bytes.
typedef struct RtInstance {
  float ofw0_x, ofw0_y, ofw0_z, ofw0_w; /* object_from_world, row 0 */
  float ofw1_x, ofw1_y, ofw1_z, ofw1_w; /* object_from_world, row 1 */
  float ofw2_x, ofw2_y, ofw2_z, ofw2_w; /* object_from_world, row 2 */
  uint instance_id;                     /* index of the instance in the scene file */
  uint node_offset;                     /* root of its BLAS in the node array */
  uint wide_root;                       /* root of its BLAS in the wide node array */
  uint flags;                           /* RT_INSTANCE_* bits */
} RtInstance;

/// Instance flag: the transform has a negative determinant (a mirror).
#define RT_INSTANCE_MIRRORED 1u

/// Ray: origin, direction (not normalised), parametric interval [tmin, tmax]. 32 bytes, the same
/// as one record of a ray file.
typedef struct RtRay {
  float o_x, o_y, o_z; /* origin */
  float tmin;          /* smallest accepted t */
  float d_x, d_y, d_z; /* direction; its length is the unit of t */
  float tmax;          /* largest accepted t */
} RtRay;

/// Closest-hit result. 32 bytes. A miss has t = +inf and both ids RT_INVALID.
typedef struct RtHit {
  float t;          /* ray parameter of the hit */
  float u, v;       /* barycentrics: p = (1-u-v) v0 + u v1 + v v2 */
  uint instance_id; /* scene instance index */
  uint prim_id;     /* triangle index in its mesh as loaded */
  uint steps;         /* nodes visited (statistics) */
  uint tri_index;     /* the triangle's slot in the triangle array (leaf order) */
  uint instance_slot; /* the instance's slot in the instance array (TLAS order) */
} RtHit;

/// Uniform per-launch parameters of the trace kernels. 16 bytes.
typedef struct RtLaunch {
  uint ray_count;      /* rays in the batch */
  uint instance_count; /* instances in the scene */
  uint tlas_root;      /* root node of the TLAS in the node array */
  uint pad0;           /* unused, zero */
} RtLaunch;

/// Pinhole camera: eye and an orthonormal frame; y of the image runs down. 64 bytes.
typedef struct RtCamera {
  float eye_x, eye_y, eye_z; /* eye position */
  float tan_half_fov;        /* tan(fov_y / 2) */
  float right_x, right_y, right_z; /* unit vector to the image's right */
  float aspect;                    /* width / height */
  float up_x, up_y, up_z; /* unit vector to the image's top */
  uint width;             /* image width in pixels */
  float fwd_x, fwd_y, fwd_z; /* unit view direction */
  uint height;               /* image height in pixels */
} RtCamera;

/// Shading attributes of one triangle, in the triangle array's (leaf) order: corner normals
/// in object space (zero when the mesh has none) and corner texture coordinates. 64 bytes.
typedef struct RtTriAttrib {
  float n0_x, n0_y, n0_z, uv0_u; /* corner 0 normal, u */
  float n1_x, n1_y, n1_z, uv0_v; /* corner 1 normal; corner 0 v */
  float n2_x, n2_y, n2_z, uv1_u; /* corner 2 normal; corner 1 u */
  float uv1_v, uv2_u, uv2_v, pad; /* corner 1 v, corner 2 u, v; unused */
} RtTriAttrib;

/// Material of one instance, in instance-slot (TLAS) order. 32 bytes.
typedef struct RtMaterial {
  float r, g, b;      /* diffuse colour (linear) */
  float mirror;       /* 0..1 reflected fraction */
  uint texture;       /* first texel of its diffuse texture, or RT_INVALID */
  uint tex_width;     /* texture width in texels */
  uint tex_height;    /* texture height in texels */
  uint flags;         /* RT_MATERIAL_* bits */
} RtMaterial;

/// Material flag: the mesh has vertex normals.
#define RT_MATERIAL_NORMALS 1u

/// Light: point (position) or directional (direction it shines towards). 32 bytes.
typedef struct RtLight {
  float x, y, z;        /* position, or unit direction */
  uint type;            /* 0 point, 1 directional */
  float r, g, b;        /* intensity (point: at distance 1, falling off with 1/d^2) */
  float pad;            /* unused */
} RtLight;

/// Per-render shading constants. 48 bytes.
typedef struct RtShade {
  uint light_count;     /* lights in the light array */
  uint width;           /* image width: ray slot i is pixel i */
  uint pixel_count;     /* width * height */
  float ambient;        /* ambient fraction of the diffuse colour */
  float sky_top_r, sky_top_g, sky_top_b, weight; /* sky towards +y; a camera ray's weight (1: samples are summed, the sum scaled by 1/spp once) */
  float sky_bottom_r, sky_bottom_g, sky_bottom_b, pad; /* sky towards -y */
} RtShade;

/* The layout table: X(struct, field, offset) for every field, S(struct, size) per struct. */
#define RT_LAYOUT(X, S)                                                                        \
  S(RtNode, 32) X(RtNode, min_x, 0) X(RtNode, min_y, 4) X(RtNode, min_z, 8)                    \
  X(RtNode, left_first, 12) X(RtNode, max_x, 16) X(RtNode, max_y, 20) X(RtNode, max_z, 24)     \
  X(RtNode, count, 28)                                                                         \
  S(RtWideNode, 256) X(RtWideNode, min_x, 0) X(RtWideNode, min_y, 32) X(RtWideNode, min_z, 64)  \
  X(RtWideNode, max_x, 96) X(RtWideNode, max_y, 128) X(RtWideNode, max_z, 160)                 \
  X(RtWideNode, child, 192) X(RtWideNode, meta, 224)                                          \
  S(RtQuantNode, 128) X(RtQuantNode, o_x, 0) X(RtQuantNode, o_z, 8) X(RtQuantNode, exps, 12)   \
  X(RtQuantNode, lo_x, 16) X(RtQuantNode, lo_z, 32) X(RtQuantNode, hi_x, 40)                   \
  X(RtQuantNode, hi_z, 56) X(RtQuantNode, child, 64) X(RtQuantNode, meta, 96)                 \
  S(RtTriPacket, 176) X(RtTriPacket, v0, 0) X(RtTriPacket, v1, 48) X(RtTriPacket, v2, 96)     \
  X(RtTriPacket, prim_id, 144) X(RtTriPacket, tri_index, 160)                                  \
  S(RtTriangle, 48) X(RtTriangle, v0_x, 0) X(RtTriangle, v0_y, 4) X(RtTriangle, v0_z, 8)       \
  X(RtTriangle, prim_id, 12) X(RtTriangle, v1_x, 16) X(RtTriangle, v1_y, 20)                   \
  X(RtTriangle, v1_z, 24) X(RtTriangle, pad1, 28) X(RtTriangle, v2_x, 32)                      \
  X(RtTriangle, v2_y, 36) X(RtTriangle, v2_z, 40) X(RtTriangle, pad2, 44)                      \
  S(RtInstance, 64) X(RtInstance, ofw0_x, 0) X(RtInstance, ofw0_y, 4)                          \
  X(RtInstance, ofw0_z, 8) X(RtInstance, ofw0_w, 12) X(RtInstance, ofw1_x, 16)                 \
  X(RtInstance, ofw1_y, 20) X(RtInstance, ofw1_z, 24) X(RtInstance, ofw1_w, 28)                \
  X(RtInstance, ofw2_x, 32) X(RtInstance, ofw2_y, 36) X(RtInstance, ofw2_z, 40)                \
  X(RtInstance, ofw2_w, 44) X(RtInstance, instance_id, 48) X(RtInstance, node_offset, 52)      \
  X(RtInstance, wide_root, 56) X(RtInstance, flags, 60)                                       \
  S(RtRay, 32) X(RtRay, o_x, 0) X(RtRay, o_y, 4) X(RtRay, o_z, 8) X(RtRay, tmin, 12)           \
  X(RtRay, d_x, 16) X(RtRay, d_y, 20) X(RtRay, d_z, 24) X(RtRay, tmax, 28)                     \
  S(RtHit, 32) X(RtHit, t, 0) X(RtHit, u, 4) X(RtHit, v, 8) X(RtHit, instance_id, 12)          \
  X(RtHit, prim_id, 16) X(RtHit, steps, 20) X(RtHit, tri_index, 24) X(RtHit, instance_slot, 28)              \
  S(RtLaunch, 16) X(RtLaunch, ray_count, 0) X(RtLaunch, instance_count, 4)                     \
  X(RtLaunch, tlas_root, 8) X(RtLaunch, pad0, 12)                                             \
  S(RtCamera, 64) X(RtCamera, eye_x, 0) X(RtCamera, eye_y, 4) X(RtCamera, eye_z, 8)            \
  X(RtCamera, tan_half_fov, 12) X(RtCamera, right_x, 16) X(RtCamera, right_y, 20)              \
  X(RtCamera, right_z, 24) X(RtCamera, aspect, 28) X(RtCamera, up_x, 32) X(RtCamera, up_y, 36) \
  X(RtCamera, up_z, 40) X(RtCamera, width, 44) X(RtCamera, fwd_x, 48) X(RtCamera, fwd_y, 52)   \
  X(RtCamera, fwd_z, 56) X(RtCamera, height, 60)                                               \
  S(RtTriAttrib, 64) X(RtTriAttrib, n0_x, 0) X(RtTriAttrib, uv0_u, 12) X(RtTriAttrib, n1_x, 16)  \
  X(RtTriAttrib, uv0_v, 28) X(RtTriAttrib, n2_x, 32) X(RtTriAttrib, uv1_u, 44)                 \
  X(RtTriAttrib, uv1_v, 48) X(RtTriAttrib, uv2_u, 52) X(RtTriAttrib, uv2_v, 56) X(RtTriAttrib, pad, 60) \
  S(RtMaterial, 32) X(RtMaterial, r, 0) X(RtMaterial, g, 4) X(RtMaterial, b, 8)                \
  X(RtMaterial, mirror, 12) X(RtMaterial, texture, 16) X(RtMaterial, tex_width, 20)            \
  X(RtMaterial, tex_height, 24) X(RtMaterial, flags, 28)                                       \
  S(RtLight, 32) X(RtLight, x, 0) X(RtLight, y, 4) X(RtLight, z, 8) X(RtLight, type, 12)       \
  X(RtLight, r, 16) X(RtLight, g, 20) X(RtLight, b, 24) X(RtLight, pad, 28)                    \
  S(RtShade, 48) X(RtShade, light_count, 0) X(RtShade, width, 4) X(RtShade, pixel_count, 8)    \
  X(RtShade, ambient, 12) X(RtShade, sky_top_r, 16) X(RtShade, weight, 28)                     \
  X(RtShade, sky_bottom_r, 32) X(RtShade, pad, 44)

#ifndef RT_DEVICE
#define RT_CHECK_OFFSET(T, f, off) static_assert(offsetof(T, f) == off, #T "." #f " offset");
#define RT_CHECK_SIZE(T, size) static_assert(sizeof(T) == size, #T " size");
RT_LAYOUT(RT_CHECK_OFFSET, RT_CHECK_SIZE)
#undef RT_CHECK_OFFSET
#undef RT_CHECK_SIZE
#endif

#endif
