/// The wide walk: 8-wide nodes whose children are slab-tested at once, leaves of 4-triangle
/// packets tested at once with the watertight test per lane, in the SIMD subset of rt_simd.h
/// shared by C++17 and OpenCL C 1.2. Include after rt_trace.h with RT_REAL float: the ray
/// setup (rt_setup, rt_instance_ray), validity and hit records are that file's, and every lane
/// does exactly the arithmetic of its scalar rt_box_entry / rt_triangle, so a triangle's t, u
/// and v are bit for bit those of the binary layout.
///
/// Order: the children a node's slab test hits are visited front to back in the node's order
/// row for the ray's octant (RtWideNode.meta: box centres sorted along the octant's diagonal,
/// made by the collapse); the first is entered at once, the others pushed, so no walk sorts
/// anything. Any-hit queries go in descending slot order instead (the collapse's lane order:
/// right binary subtrees first), which tests fewer nodes and packets on the shadow rays of the
/// dragon, the armadillos and the swarm than front to back, back to front or largest box first
/// (callgrind instructions on the dragon's: 32.0M, 35.8M, 34.8M, 36.7M). Popped entries whose
/// entry distance is past the current hit are skipped. The structure of Embree's BVH8
/// single-ray traversal (Wald et al., "Embree: a kernel framework for efficient CPU ray
/// tracing", 2014) with tinybvh's octant order rows in place of its distance sort.

/* The node type: RtWideNode, or with RT_QUANT the compressed RtQuantNode (same children). */
#ifdef RT_QUANT
#define RT_WNODE RtQuantNode
#else
#define RT_WNODE RtWideNode
#endif

/// The ray in one space as the wide slab test wants it: splats of origin and reciprocal
/// direction, and per axis which of a box's planes is met first.
typedef struct RtWideRay {
  rt_float8 o_x, o_y, o_z;    /* origin */
  rt_float8 id_x, id_y, id_z; /* 1 / direction */
  int neg_x, neg_y, neg_z;    /* direction component < 0: the max plane is the near one */
  int order_shift;            /* RtWideNode.meta bit of the ray's order row */
  int order_back;             /* 1: read the row from the back (direction x < 0) */
} RtWideRay;

/// Arrays of the flattened scene in the wide layout.
typedef struct RtWideView {
  RT_GLOBAL const RT_WNODE* nodes;       /* all BLAS wide nodes, absolute indices */
  RT_GLOBAL const RtTriPacket* packets;  /* all BLAS triangle packets */
  RT_GLOBAL const RT_WNODE* tlas;        /* wide TLAS; leaves index instances */
  RT_GLOBAL const RtInstance* instances; /* instances in TLAS leaf order */
  uint tlas_root;                        /* RT_INVALID when there is no TLAS */
  RT_GLOBAL const uint* masks;           /* instance masks by slot, or 0 (RtSceneView's) */
  uint ray_mask;                         /* the ray's mask (RT_SEES) */
} RtWideView;

/// A walk's stack of pending children: node or leaf start, leaf size (0: inner), entry t.
typedef struct RtWideWalk {
  uint sp;
  uint node[RT_WIDE_STACK];
  uint count[RT_WIDE_STACK];
  float t[RT_WIDE_STACK];
} RtWideWalk;

RT_HOT RtWideRay rt_wide_ray(const RtRaySetup* r) {
  RtWideRay w;
  w.o_x = rt_splat8(r->o.x);
  w.o_y = rt_splat8(r->o.y);
  w.o_z = rt_splat8(r->o.z);
  w.id_x = rt_splat8(r->inv_d.x);
  w.id_y = rt_splat8(r->inv_d.y);
  w.id_z = rt_splat8(r->inv_d.z);
  w.neg_x = r->inv_d.x < 0.0f;
  w.neg_y = r->inv_d.y < 0.0f;
  w.neg_z = r->inv_d.z < 0.0f;
  /* the octant by d < 0, so that a zero's sign (which picks the slab planes) never changes
     the walk's order and with it which of two tied triangles is reported */
  int bx = r->d.x < 0.0f, by = r->d.y < 0.0f, bz = r->d.z < 0.0f;
  w.order_back = bx;
  w.order_shift = (int)RT_ORDER_SHIFT + 3 * ((by ^ bx) + 2 * (bz ^ bx));
  return w;
}

/// Slab test of eight boxes given as rows (rt_box_entry per lane); entry distances into
/// *entry, returns the bit mask of the boxes the ray enters within [tmin, tmax].
RT_HOT uint rt_wide_slabs(const RtWideRay* w, rt_float8 min_x, rt_float8 min_y, rt_float8 min_z, rt_float8 max_x,
                         rt_float8 max_y, rt_float8 max_z, float tmin, float tmax, rt_float8* entry) {
#ifdef RT_PLAIN_SLAB
  const float widen = 1.0f;
#else
  const float widen = 1.0f + 2.0f * (3.0f * RT_REAL_EPS) / (1.0f - 3.0f * RT_REAL_EPS);
#endif
  const rt_float8 wv = rt_splat8(widen);
  rt_float8 t0 = rt_splat8(tmin), t1 = rt_splat8(tmax);
  rt_float8 a, b;
  a = ((w->neg_x ? max_x : min_x) - w->o_x) * w->id_x;
  b = ((w->neg_x ? min_x : max_x) - w->o_x) * w->id_x * wv;
  t0 = RT_SELECT8(t0, a, a > t0);
  t1 = RT_SELECT8(t1, b, b < t1);
  a = ((w->neg_y ? max_y : min_y) - w->o_y) * w->id_y;
  b = ((w->neg_y ? min_y : max_y) - w->o_y) * w->id_y * wv;
  t0 = RT_SELECT8(t0, a, a > t0);
  t1 = RT_SELECT8(t1, b, b < t1);
  a = ((w->neg_z ? max_z : min_z) - w->o_z) * w->id_z;
  b = ((w->neg_z ? min_z : max_z) - w->o_z) * w->id_z * wv;
  t0 = RT_SELECT8(t0, a, a > t0);
  t1 = RT_SELECT8(t1, b, b < t1);
  *entry = t0;
  return rt_bits8(t0 <= t1);
}

#ifdef RT_QUANT
/// One axis of a compressed node's child boxes: origin + step * q (the product is exact).
RT_HOT rt_float8 rt_dequant(float o, uint exp, RT_GLOBAL const uchar_t* q) {
  return rt_splat8(o) + rt_splat8(RT_AS_FLOAT((int)(exp << 23))) * rt_bytes8(q);
}

/// The slab test of a compressed node's children; lanes not in use never count as hit (their
/// quantised boxes are empty, but the widening could make a thin empty box look entered).
RT_HOT uint rt_wide_boxes(const RtWideRay* w, RT_GLOBAL const RtQuantNode* n, float tmin, float tmax,
                         rt_float8* entry) {
  uint e = n->exps;
  uint ex = e & 0xFFu, ey = (e >> 8) & 0xFFu, ez = (e >> 16) & 0xFFu;
  uint bits = rt_wide_slabs(w, rt_dequant(n->o_x, ex, n->lo_x), rt_dequant(n->o_y, ey, n->lo_y),
                            rt_dequant(n->o_z, ez, n->lo_z), rt_dequant(n->o_x, ex, n->hi_x),
                            rt_dequant(n->o_y, ey, n->hi_y), rt_dequant(n->o_z, ez, n->hi_z), tmin, tmax, entry);
  return bits & (e >> 24);
}
#else
/// The slab test of a wide node's children.
RT_HOT uint rt_wide_boxes(const RtWideRay* w, RT_GLOBAL const RtWideNode* n, float tmin, float tmax,
                         rt_float8* entry) {
  return rt_wide_slabs(w, n->min_x, n->min_y, n->min_z, n->max_x, n->max_y, n->max_z, tmin, tmax, entry);
}
#endif

/// Writes a pending child into stack entry j.
RT_HOT void rt_wide_put(RtWideWalk* k, uint j, uint node, uint meta, float t) {
  k->node[j] = node;
  k->count[j] = meta & RT_LEAF_MASK;
  k->t[j] = t;
}

/// Starts a walk at an inner root node (the root's own box is not stored: its children are
/// the first test).
RT_FN void rt_wide_begin(RtWideWalk* k, uint root) {
  k->sp = 1;
  k->node[0] = root;
  k->count[0] = 0;
  k->t[0] = -RT_REAL_INF;
}

/// A node's children in the walk's order: slot[r] is the slot of the child at rank r (the ray's
/// order row, read from the back for d.x < 0, or for any hit the slots from the highest down).
/// Returns the hit slots `bits` as ranks: bit r set where the child at rank r is hit.
RT_HOT uint rt_wide_order(RT_GLOBAL const uint* meta, int order_shift, int order_back, int ordered, uint bits,
                          int* slot) {
  rt_int8 rank = rt_iset8(7, 6, 5, 4, 3, 2, 1, 0);
  if (ordered) {
    rank = (rt_load8u(meta) >> rt_isplat8(order_shift)) & rt_isplat8(7);
    if (order_back) rank = rt_reverse8(rank);
  }
  RT_STORE8I(rank, slot);
  return rt_bits8(((rt_isplat8((int)bits) >> rank) & rt_isplat8(1)) != rt_isplat8(0));
}

/// Advances the walk to the next leaf the ray enters before tmax; its start and size go to
/// *first and *count. Returns 0 when the walk is done. One walk serves the TLAS and the BLAS.
/// A node whose slab test hits one child goes on to it without the stack; one that hits
/// several goes on to the first of them (in the ray's order row when `ordered`, else the
/// highest slot) and pushes the others behind it, the next in order on top.
RT_HOT int rt_wide_next(RtWideWalk* k, RT_GLOBAL const RT_WNODE* nodes, const RtWideRay* w, float tmin,
                       float tmax, int ordered, uint* steps, uint* first, uint* count) {
  while (k->sp > 0) {
    k->sp--;
    if (!(k->t[k->sp] < tmax)) continue;
    uint node = k->node[k->sp], c = k->count[k->sp];
    while (c == 0) {
      RT_GLOBAL const RT_WNODE* n = nodes + node;
      (*steps)++;
      rt_float8 entry;
      uint bits = rt_wide_boxes(w, n, tmin, tmax, &entry);
      if (bits == 0) break;
      if ((bits & (bits - 1u)) == 0) {
        uint i = rt_ctz(bits);
        node = n->child[i];
        c = n->meta[i] & RT_LEAF_MASK;
        continue;
      }
      float et[RT_WIDTH];
      RT_STORE8(entry, et);
      int slot[RT_WIDTH];
      bits = rt_wide_order(n->meta, w->order_shift, w->order_back, ordered, bits, slot);
      uint r = rt_ctz(bits);
      bits &= bits - 1u;
      uint i = (uint)slot[r];
      /* the nearest remaining child goes on top: entries [sp, sp + pending) far to near */
      uint j = k->sp + rt_popcount(bits);
      k->sp = j;
      while (bits) {
        r = rt_ctz(bits);
        bits &= bits - 1u;
        uint s = (uint)slot[r];
        rt_wide_put(k, --j, n->child[s], n->meta[s], et[s]);
      }
      node = n->child[i];
      c = n->meta[i] & RT_LEAF_MASK;
    }
    if (c > 0) {
      *first = node;
      *count = c;
      return 1;
    }
  }
  return 0;
}

/// Watertight test (rt_triangle) of the four triangles of a packet at once: the lanes with
/// tmin < t < tmax as bits, and per lane t, the unscaled barycentrics v, w and 1 / det. The
/// packet's rows are read in the ray's axis permutation, so each lane does rt_triangle's
/// arithmetic without selecting axes.
RT_HOT uint rt_packet_test(const RtRaySetup* r, RT_GLOBAL const RtTriPacket* p, float tmax, rt_float4* t_out,
                           rt_float4* v_out, rt_float4* w_out, rt_float4* inv_out) {
  const int kx = r->kx, ky = r->ky, kz = r->kz;
  rt_float4 okx = rt_splat4(rt_axis(r->o, kx)), oky = rt_splat4(rt_axis(r->o, ky));
  rt_float4 okz = rt_splat4(rt_axis(r->o, kz));
  rt_float4 sx = rt_splat4(r->sx), sy = rt_splat4(r->sy), sz = rt_splat4(r->sz);
  rt_float4 az = p->v0[kz] - okz, bz = p->v1[kz] - okz, cz = p->v2[kz] - okz;
  rt_float4 ax = (p->v0[kx] - okx) - sx * az, ay = (p->v0[ky] - oky) - sy * az;
  rt_float4 bx = (p->v1[kx] - okx) - sx * bz, by = (p->v1[ky] - oky) - sy * bz;
  rt_float4 cx = (p->v2[kx] - okx) - sx * cz, cy = (p->v2[ky] - oky) - sy * cz;
  rt_float4 u = cx * by - cy * bx;
  rt_float4 v = ax * cy - ay * cx;
  rt_float4 w = bx * ay - by * ax;
  const rt_float4 zero = rt_splat4(0.0f);
  rt_int4 outside = ((u < zero) | (v < zero) | (w < zero)) & ((u > zero) | (v > zero) | (w > zero));
  rt_float4 det = u + v + w;
  rt_float4 inv_det = rt_splat4(1.0f) / det;
  rt_float4 t = (u * inv_det) * (sz * az) + (v * inv_det) * (sz * bz) + (w * inv_det) * (sz * cz);
  rt_int4 ok = ~outside & (det != zero) & (det == det) & (t > rt_splat4(r->tmin)) & (t < rt_splat4(tmax));
  *t_out = t;
  *v_out = v;
  *w_out = w;
  *inv_out = inv_det;
  return rt_bits4(ok);
}

#ifdef RT_GPU
/// Lane i of a packet's watertight test in scalars (rt_packet_test's arithmetic for that lane,
/// so the same t, u and v): 1 when tmin < t < tmax, with t and the barycentrics in *t, *u, *v.
/// The GPU walk tests a packet's triangles one at a time: four lanes of every vertex row in
/// vectors cost a GPU's registers four times over.
RT_HOT int rt_packet_lane(const RtRaySetup* r, RT_GLOBAL const RtTriPacket* p, uint i, float tmax, float* t_out,
                          float* u_out, float* v_out) {
  const int kx = r->kx, ky = r->ky, kz = r->kz;
  const float okx = rt_axis(r->o, kx), oky = rt_axis(r->o, ky), okz = rt_axis(r->o, kz);
  RT_GLOBAL const float* v0x = (RT_GLOBAL const float*)&p->v0[kx];
  RT_GLOBAL const float* v0y = (RT_GLOBAL const float*)&p->v0[ky];
  RT_GLOBAL const float* v0z = (RT_GLOBAL const float*)&p->v0[kz];
  RT_GLOBAL const float* v1x = (RT_GLOBAL const float*)&p->v1[kx];
  RT_GLOBAL const float* v1y = (RT_GLOBAL const float*)&p->v1[ky];
  RT_GLOBAL const float* v1z = (RT_GLOBAL const float*)&p->v1[kz];
  RT_GLOBAL const float* v2x = (RT_GLOBAL const float*)&p->v2[kx];
  RT_GLOBAL const float* v2y = (RT_GLOBAL const float*)&p->v2[ky];
  RT_GLOBAL const float* v2z = (RT_GLOBAL const float*)&p->v2[kz];
  float az = v0z[i] - okz, bz = v1z[i] - okz, cz = v2z[i] - okz;
  float ax = (v0x[i] - okx) - r->sx * az, ay = (v0y[i] - oky) - r->sy * az;
  float bx = (v1x[i] - okx) - r->sx * bz, by = (v1y[i] - oky) - r->sy * bz;
  float cx = (v2x[i] - okx) - r->sx * cz, cy = (v2y[i] - oky) - r->sy * cz;
  float u = cx * by - cy * bx;
  float v = ax * cy - ay * cx;
  float w = bx * ay - by * ax;
  if ((u < 0.0f || v < 0.0f || w < 0.0f) && (u > 0.0f || v > 0.0f || w > 0.0f)) return 0;
  float det = u + v + w;
  float inv_det = 1.0f / det;
  float t = (u * inv_det) * (r->sz * az) + (v * inv_det) * (r->sz * bz) + (w * inv_det) * (r->sz * cz);
  if (!(det != 0.0f && det == det && t > r->tmin && t < tmax)) return 0;
  *t_out = t;
  *u_out = v * inv_det;
  *v_out = w * inv_det;
  return 1;
}

/// rt_packet's contract, lane by lane in scalars (the nearest lane wins, ties to the lowest).
RT_HOT int rt_packet(const RtRaySetup* r, RT_GLOBAL const RtTriPacket* p, RtHitR* hit, int any) {
  int found = 0;
  for (uint i = 0; i < RT_PACKET; ++i) {
    float t, u, v;
    if (!rt_packet_lane(r, p, i, hit->t, &t, &u, &v)) continue;
    if (any) return 1;
    hit->t = t;
    hit->u = u;
    hit->v = v;
    hit->prim_id = p->prim_id[i];
    hit->tri_index = p->tri_index[i];
    found = 1;
  }
  return found;
}

/// rt_packet_all's contract, lane by lane in scalars.
RT_HOT void rt_packet_all(const RtRaySetup* r, RT_GLOBAL const RtTriPacket* p, float tmax, uint instance_id,
                          uint slot, RtHitList* l) {
  for (uint i = 0; i < RT_PACKET; ++i) {
    float t, u, v;
    if (rt_packet_lane(r, p, i, tmax, &t, &u, &v))
      rt_list_add(l, t, u, v, instance_id, p->prim_id[i], p->tri_index[i], slot);
  }
}
#else
/// rt_packet_test for a query. Closest hit: the nearest lane with tmin < t < hit->t updates
/// the hit (ties: the lowest lane, as a scalar loop would); any != 0 returns 1 at the first
/// lane that hits. Returns 1 on an update.
RT_HOT int rt_packet(const RtRaySetup* r, RT_GLOBAL const RtTriPacket* p, RtHitR* hit, int any) {
  rt_float4 t, v, w, inv_det;
  uint bits = rt_packet_test(r, p, hit->t, &t, &v, &w, &inv_det);
  if (bits == 0) return 0;
  if (any) return 1;
  float tl[RT_PACKET], vl[RT_PACKET], wl[RT_PACKET], il[RT_PACKET];
  RT_STORE4(t, tl);
  uint best = rt_ctz(bits);
  bits &= bits - 1u;
  while (bits) {
    uint i = rt_ctz(bits);
    bits &= bits - 1u;
    if (tl[i] < tl[best]) best = i;
  }
  RT_STORE4(v, vl);
  RT_STORE4(w, wl);
  RT_STORE4(inv_det, il);
  hit->t = tl[best];
  hit->u = vl[best] * il[best];
  hit->v = wl[best] * il[best];
  hit->prim_id = p->prim_id[best];
  hit->tri_index = p->tri_index[best];
  return 1;
}

/// Every lane of a packet with tmin < t < tmax into an all-hits list (rt_list_add).
RT_HOT void rt_packet_all(const RtRaySetup* r, RT_GLOBAL const RtTriPacket* p, float tmax, uint instance_id,
                          uint slot, RtHitList* l) {
  rt_float4 t, v, w, inv_det;
  uint bits = rt_packet_test(r, p, tmax, &t, &v, &w, &inv_det);
  if (bits == 0) return;
  float tl[RT_PACKET], vl[RT_PACKET], wl[RT_PACKET], il[RT_PACKET];
  RT_STORE4(t, tl);
  RT_STORE4(v, vl);
  RT_STORE4(w, wl);
  RT_STORE4(inv_det, il);
  while (bits) {
    uint i = rt_ctz(bits);
    bits &= bits - 1u;
    rt_list_add(l, tl[i], vl[i] * il[i], wl[i] * il[i], instance_id, p->prim_id[i], p->tri_index[i], slot);
  }
}

#endif

/* The walk the queries below take: rt_wide_next, or with RT_GPU the GPU-shaped one
   (rt_trace_gpu.h), which enters the same nodes in the same order. */
#ifdef RT_GPU
#include "rt_trace_gpu.h"
#define RT_WALK_RAY RtGpuRay
#define RT_WALK RtGpuWalk
#define RT_WALK_RAY_OF rt_gpu_ray
#define RT_WALK_BEGIN rt_gpu_begin
#define RT_WALK_NEXT rt_gpu_next
#else
#define RT_WALK_RAY RtWideRay
#define RT_WALK RtWideWalk
#define RT_WALK_RAY_OF rt_wide_ray
#define RT_WALK_BEGIN rt_wide_begin
#define RT_WALK_NEXT rt_wide_next
#endif

/// Walks one wide BLAS with a ray in its object space; any != 0 stops at the first hit.
RT_HOT int rt_wide_blas(RtWideView s, uint root, const RtRaySetup* r, RtHitR* hit, int any) {
  RT_WALK_RAY w = RT_WALK_RAY_OF(r);
  RT_WALK k;
  RT_WALK_BEGIN(&k, root);
  uint first, count, steps = 0;
  int found = 0;
  while (RT_WALK_NEXT(&k, s.nodes, &w, r->tmin, hit->t, !any, &steps, &first, &count)) {
    for (uint i = 0; i < count; ++i) {
      if (rt_packet(r, s.packets + first + i, hit, any)) {
        found = 1;
        if (any) break;
      }
    }
    if (found && any) break;
  }
  hit->steps += steps;
  return found;
}

/// Two-level query over the wide TLAS and BLASes (rt_query_tlas's contract).
RT_HOT int rt_wide_query_tlas(RtWideView s, RtVec o, RtVec d, float tmin, RtHitR* hit, int any) {
  if (!rt_ray_valid(o, d, tmin, hit->t) || s.tlas_root == RT_INVALID) return 0;
  RtRaySetup wr = rt_setup(o, d, tmin);
  RT_WALK_RAY w = RT_WALK_RAY_OF(&wr);
  RT_WALK k;
  RT_WALK_BEGIN(&k, s.tlas_root);
  uint first, count, steps = 0;
  int found = 0;
  while (RT_WALK_NEXT(&k, s.tlas, &w, tmin, hit->t, !any, &steps, &first, &count)) {
    for (uint i = 0; i < count; ++i) {
      RT_GLOBAL const RtInstance* in = s.instances + first + i;
      if (!RT_SEES(s, first + i)) continue;
      RtRaySetup orr = rt_instance_ray(in, o, d, tmin);
      if (rt_wide_blas(s, in->wide_root, &orr, hit, any)) {
        hit->instance_id = in->instance_id;
        hit->instance_slot = first + i;
        found = 1;
        if (any) break;
      }
    }
    if (found && any) break;
  }
  hit->steps += steps;
  return found;
}

/// Single-BLAS query (one identity instance): rt_query_single's contract in the wide layout.
RT_HOT int rt_wide_query_single(RtWideView s, RtVec o, RtVec d, float tmin, RtHitR* hit, int any) {
  if (!rt_ray_valid(o, d, tmin, hit->t)) return 0;
  if (!RT_SEES(s, 0)) return 0;
  RtRaySetup r = rt_setup(o, d, tmin);
  if (rt_wide_blas(s, 0, &r, hit, any)) {
    hit->instance_id = 0;
    hit->instance_slot = 0;
    return 1;
  }
  return 0;
}
/// Every hit with tmin < t < tmax of one wide BLAS (a ray in its object space) into the list;
/// the walk goes in slot order, as any-hit queries do: the list orders the hits.
RT_HOT void rt_wide_blas_all(RtWideView s, uint root, const RtRaySetup* r, float tmax, uint instance_id, uint slot,
                             RtHitList* l, uint* steps) {
  RT_WALK_RAY w = RT_WALK_RAY_OF(r);
  RT_WALK k;
  RT_WALK_BEGIN(&k, root);
  uint first, count;
  while (RT_WALK_NEXT(&k, s.nodes, &w, r->tmin, tmax, 0, steps, &first, &count))
    for (uint i = 0; i < count; ++i) rt_packet_all(r, s.packets + first + i, tmax, instance_id, slot, l);
}

/// rt_query_all's contract in the wide layout (single: one identity instance, no TLAS walk).
RT_HOT uint rt_wide_query_all(RtWideView s, int single, RtVec o, RtVec d, float tmin, float tmax, RtHitList* l) {
  uint steps = 0;
  if (!rt_ray_valid(o, d, tmin, tmax)) return l->count;
  if (single) {
    RtRaySetup r = rt_setup(o, d, tmin);
    if (RT_SEES(s, 0)) rt_wide_blas_all(s, 0, &r, tmax, 0, 0, l, &steps);
    return l->count;
  }
  if (s.tlas_root == RT_INVALID) return l->count;
  RtRaySetup wr = rt_setup(o, d, tmin);
  RT_WALK_RAY w = RT_WALK_RAY_OF(&wr);
  RT_WALK k;
  RT_WALK_BEGIN(&k, s.tlas_root);
  uint first, count;
  while (RT_WALK_NEXT(&k, s.tlas, &w, tmin, tmax, 0, &steps, &first, &count)) {
    for (uint i = 0; i < count; ++i) {
      if (!RT_SEES(s, first + i)) continue;
      RT_GLOBAL const RtInstance* in = s.instances + first + i;
      RtRaySetup orr = rt_instance_ray(in, o, d, tmin);
      rt_wide_blas_all(s, in->wide_root, &orr, tmax, in->instance_id, first + i, l, &steps);
    }
  }
  return l->count;
}
#undef RT_WALK_RAY
#undef RT_WALK
#undef RT_WALK_RAY_OF
#undef RT_WALK_BEGIN
#undef RT_WALK_NEXT
#undef RT_WNODE
