/// The one traversal: ray setup, the robust slab test, the watertight triangle test and the
/// ordered two-level walk, written once in the subset of C shared by C++17 and OpenCL C 1.2.
///
/// Precision-generic: the includer defines RT_REAL (float or double; RT_REAL_IS_FLOAT too for
/// float, which lets the ray setup use rt_simd.h), RT_REAL_INF, RT_REAL_EPS
/// (unit roundoff) and the RT_SQRT/RT_ABS/RT_ISFINITE/RT_ISNAN functions, then includes this
/// file. There is deliberately no include guard: the host includes it once per precision,
/// each time inside its own namespace (see src/trace/traverse.h); OpenCL includes it once.
///
/// Methods: slab test of Ize, "Robust BVH Ray Traversal" (JCGT 2013): NaN-ignoring comparisons
/// and the far distance widened by 1 + 2 gamma(3); watertight ray/triangle test of Woop, Benthin
/// and Wald (JCGT 2013). The direction is never normalised, so t of an instance hit is the
/// world-space t. RT_PLAIN_SLAB swaps in the plain slab test (no widening of the far distance)
/// and RT_PLAIN_TRIANGLE the plain Moeller-Trumbore test: only `clrt bench --methods` sets
/// them, one at a time or both, to measure what each robust method costs.

/// Three reals; plain struct, no operators, so the same code compiles on both sides.
typedef struct RtVec {
  RT_REAL x, y, z;
} RtVec;

RT_FN RtVec rt_vec(RT_REAL x, RT_REAL y, RT_REAL z) {
  RtVec v;
  v.x = x;
  v.y = y;
  v.z = z;
  return v;
}
RT_FN RtVec rt_sub(RtVec a, RtVec b) { return rt_vec(a.x - b.x, a.y - b.y, a.z - b.z); }
RT_FN RT_REAL rt_axis(RtVec v, int axis) { return axis == 0 ? v.x : (axis == 1 ? v.y : v.z); }

/// A ray prepared for traversal in one space (world, or one instance's object space).
typedef struct RtRaySetup {
  RtVec o, d;                /* origin and direction */
  RtVec inv_d;               /* 1 / d per component (+-inf for +-0) */
  int kx, ky, kz;            /* Woop's axis permutation: kz = largest |d| */
  RT_REAL sx, sy, sz;        /* Woop's shear constants */
  RT_REAL tmin;              /* lower end of the interval */
} RtRaySetup;

/// Accumulated result of a query, in the working precision.
typedef struct RtHitR {
  RT_REAL t, u, v;
  uint instance_id, prim_id;
  uint steps;
  uint tri_index, instance_slot; /* slots in the triangle and instance arrays */
} RtHitR;

/// Global arrays of the flattened scene (see src/bvh/scene_buffers.h).
typedef struct RtSceneView {
  RT_GLOBAL const RtNode* nodes;         /* all BLAS nodes, absolute indices */
  RT_GLOBAL const RtTriangle* tris;      /* all BLAS triangles, leaf order */
  RT_GLOBAL const RtNode* tlas;          /* TLAS nodes; leaves index instances */
  RT_GLOBAL const RtInstance* instances; /* instances in TLAS leaf order */
  uint tlas_root;                        /* root of the TLAS */
  RT_GLOBAL const uint* masks;           /* instance masks by slot, or 0: the scene has none */
  uint ray_mask;                         /* the ray's mask (rt_sees) */
#ifndef RT_DEVICE
  const double* ofw_rows; /* host only: object_from_world rows in double, 12 a slot, or 0 (the instances' floats) */
#endif
} RtSceneView;

#ifndef RT_SEES
/// Whether a ray sees the instance in `slot`: the scene has no masks, or its mask shares a bit
/// with the ray's (Embree's and OptiX's visibility masks). Kernels built without RT_MASKS leave
/// the test out.
#if defined(RT_DEVICE) && !defined(RT_MASKS)
#define RT_SEES(s, slot) 1
#else
#define RT_SEES(s, slot) (!(s).masks || ((s).masks[slot] & (s).ray_mask) != 0u)
#endif
#endif

/// Where an all-hits query puts its hits: the `cap` nearest in out[0 .. cap), ordered by t,
/// then instance id, then primitive (so the walk's order never shows); `count` counts every
/// hit, those past cap too, so a caller whose room was short knows how much it needs.
typedef struct RtHitList {
  RT_GLOBAL RtHit* out;
  uint cap;
  uint count;
} RtHitList;

/// Ordered-walk state: the node to visit next and a fixed stack of (node, entry t). On a GPU
/// (RT_GPU) the stack keeps the node alone, 4 bytes an entry, and a pop tests the node's box
/// again (rt_walk_pop): two walks' stacks of (node, t) were 1,040 bytes a work-item.
typedef struct RtWalk {
  uint node;
  uint sp;
  uint stack[RT_MAX_DEPTH];
#ifndef RT_GPU
  RT_REAL stack_t[RT_MAX_DEPTH];
#endif
} RtWalk;


/// True when a ray can be traced: finite origin and direction, non-zero direction and an
/// ordered, non-NaN interval. Other rays are misses (and never occluded), at constant cost.
/// In float the six coordinates are checked in one vector: x - x is 0 exactly when x is finite.
RT_HOT int rt_ray_valid(RtVec o, RtVec d, RT_REAL tmin, RT_REAL tmax) {
#ifdef RT_REAL_IS_FLOAT
  const rt_float8 zero = rt_splat8(0.0f);
  rt_float8 v = rt_set8(o.x, o.y, o.z, d.x, d.y, d.z, 0.0f, 0.0f);
  if (rt_bits8((v - v) == zero) != 0xFFu || (rt_bits8(v == zero) & 0x38u) == 0x38u) return 0;
#else
  if (!(RT_ISFINITE(o.x) && RT_ISFINITE(o.y) && RT_ISFINITE(o.z))) return 0;
  if (!(RT_ISFINITE(d.x) && RT_ISFINITE(d.y) && RT_ISFINITE(d.z))) return 0;
  if (d.x == (RT_REAL)0 && d.y == (RT_REAL)0 && d.z == (RT_REAL)0) return 0;
#endif
  if (RT_ISNAN(tmin) || RT_ISNAN(tmax) || !(tmin <= tmax) || !(tmin < RT_REAL_INF)) return 0;
  return 1;
}

/// Precomputes the reciprocal direction and Woop's shear for a ray in one space. In float
/// (RT_REAL_IS_FLOAT) the five quotients are one 8-lane vector division on CPUs: the same IEEE
/// quotients, a fraction of the latency of five scalar ones.
RT_HOT RtRaySetup rt_setup(RtVec o, RtVec d, RT_REAL tmin) {
  RtRaySetup r;
  r.o = o;
  r.d = d;
  RT_REAL ax = RT_ABS(d.x), ay = RT_ABS(d.y), az = RT_ABS(d.z);
  r.kz = (ax >= ay && ax >= az) ? 0 : (ay >= az ? 1 : 2);
  r.kx = r.kz == 2 ? 0 : r.kz + 1;
  r.ky = r.kx == 2 ? 0 : r.kx + 1;
  if (rt_axis(d, r.kz) < (RT_REAL)0) {
    int k = r.kx;
    r.kx = r.ky;
    r.ky = k;
  }
  RT_REAL dz = rt_axis(d, r.kz);
#if defined(RT_REAL_IS_FLOAT) && !defined(RT_GPU) /* a GPU divides in scalars, in its registers */
  rt_float8 q = rt_set8(1.0f, 1.0f, 1.0f, rt_axis(d, r.kx), rt_axis(d, r.ky), 1.0f, 1.0f, 1.0f) /
                rt_set8(d.x, d.y, d.z, dz, dz, 1.0f, 1.0f, 1.0f);
  float qs[8];
  RT_STORE8(q, qs);
  r.inv_d = rt_vec(qs[0], qs[1], qs[2]);
  r.sx = qs[3];
  r.sy = qs[4];
  r.sz = qs[r.kz]; /* 1 / dz, the same quotient */
#else
  r.inv_d = rt_vec((RT_REAL)1 / d.x, (RT_REAL)1 / d.y, (RT_REAL)1 / d.z);
  r.sx = rt_axis(d, r.kx) / dz;
  r.sy = rt_axis(d, r.ky) / dz;
  r.sz = (RT_REAL)1 / dz;
#endif
  r.tmin = tmin;
  return r;
}

/// Entry distance of the ray into a node's box within [tmin, tmax], or +inf on a miss.
/// NaNs from 0 * inf (origin on a slab plane, zero direction component) are ignored by the
/// comparisons, which keeps such a ray inside that slab.
RT_FN RT_REAL rt_box_entry(const RtRaySetup* r, RT_GLOBAL const RtNode* n, RT_REAL tmax) {
#ifdef RT_PLAIN_SLAB
  const RT_REAL widen = (RT_REAL)1; /* the plain slab test: no widening */
#else
  const RT_REAL widen = (RT_REAL)1 + (RT_REAL)2 * ((RT_REAL)3 * RT_REAL_EPS) /
                                         ((RT_REAL)1 - (RT_REAL)3 * RT_REAL_EPS);
#endif
  RT_REAL t0 = r->tmin, t1 = tmax;
  RT_REAL a, b, s;
  a = ((RT_REAL)n->min_x - r->o.x) * r->inv_d.x;
  b = ((RT_REAL)n->max_x - r->o.x) * r->inv_d.x;
  if (r->inv_d.x < (RT_REAL)0) { s = a; a = b; b = s; }
  b = b * widen;
  t0 = a > t0 ? a : t0;
  t1 = b < t1 ? b : t1;
  a = ((RT_REAL)n->min_y - r->o.y) * r->inv_d.y;
  b = ((RT_REAL)n->max_y - r->o.y) * r->inv_d.y;
  if (r->inv_d.y < (RT_REAL)0) { s = a; a = b; b = s; }
  b = b * widen;
  t0 = a > t0 ? a : t0;
  t1 = b < t1 ? b : t1;
  a = ((RT_REAL)n->min_z - r->o.z) * r->inv_d.z;
  b = ((RT_REAL)n->max_z - r->o.z) * r->inv_d.z;
  if (r->inv_d.z < (RT_REAL)0) { s = a; a = b; b = s; }
  b = b * widen;
  t0 = a > t0 ? a : t0;
  t1 = b < t1 ? b : t1;
  return t0 <= t1 ? t0 : RT_REAL_INF;
}

/// Watertight ray/triangle test (Woop et al. 2013, without backface culling). On a hit with
/// tmin < t < hit->t it updates t, u, v and prim_id and returns 1. Zero-area triangles
/// (det == 0) and rays in the triangle's plane never hit.
RT_FN int rt_triangle(const RtRaySetup* r, RT_GLOBAL const RtTriangle* tri, uint tri_index, RtHitR* hit) {
#ifdef RT_PLAIN_TRIANGLE
  /* The plain Moeller-Trumbore test (not watertight), only to measure what robustness costs. */
  RtVec v0 = rt_vec(tri->v0_x, tri->v0_y, tri->v0_z);
  RtVec e1 = rt_sub(rt_vec(tri->v1_x, tri->v1_y, tri->v1_z), v0);
  RtVec e2 = rt_sub(rt_vec(tri->v2_x, tri->v2_y, tri->v2_z), v0);
  RtVec p = rt_vec(r->d.y * e2.z - r->d.z * e2.y, r->d.z * e2.x - r->d.x * e2.z, r->d.x * e2.y - r->d.y * e2.x);
  RT_REAL det = e1.x * p.x + e1.y * p.y + e1.z * p.z;
  if (det == (RT_REAL)0) return 0;
  RT_REAL inv = (RT_REAL)1 / det;
  RtVec sv = rt_sub(r->o, v0);
  RT_REAL bu = (sv.x * p.x + sv.y * p.y + sv.z * p.z) * inv;
  if (bu < (RT_REAL)0 || bu > (RT_REAL)1) return 0;
  RtVec q = rt_vec(sv.y * e1.z - sv.z * e1.y, sv.z * e1.x - sv.x * e1.z, sv.x * e1.y - sv.y * e1.x);
  RT_REAL bv = (r->d.x * q.x + r->d.y * q.y + r->d.z * q.z) * inv;
  if (bv < (RT_REAL)0 || bu + bv > (RT_REAL)1) return 0;
  RT_REAL tp = (e2.x * q.x + e2.y * q.y + e2.z * q.z) * inv;
  if (!(tp > r->tmin && tp < hit->t)) return 0;
  hit->t = tp;
  hit->u = bu;
  hit->v = bv;
  hit->prim_id = tri->prim_id;
  hit->tri_index = tri_index;
  return 1;
#else
  RtVec a = rt_sub(rt_vec(tri->v0_x, tri->v0_y, tri->v0_z), r->o);
  RtVec b = rt_sub(rt_vec(tri->v1_x, tri->v1_y, tri->v1_z), r->o);
  RtVec c = rt_sub(rt_vec(tri->v2_x, tri->v2_y, tri->v2_z), r->o);
  RT_REAL az = rt_axis(a, r->kz), bz = rt_axis(b, r->kz), cz = rt_axis(c, r->kz);
  RT_REAL ax = rt_axis(a, r->kx) - r->sx * az, ay = rt_axis(a, r->ky) - r->sy * az;
  RT_REAL bx = rt_axis(b, r->kx) - r->sx * bz, by = rt_axis(b, r->ky) - r->sy * bz;
  RT_REAL cx = rt_axis(c, r->kx) - r->sx * cz, cy = rt_axis(c, r->ky) - r->sy * cz;
  RT_REAL u = cx * by - cy * bx;
  RT_REAL v = ax * cy - ay * cx;
  RT_REAL w = bx * ay - by * ax;
  if ((u < (RT_REAL)0 || v < (RT_REAL)0 || w < (RT_REAL)0) &&
      (u > (RT_REAL)0 || v > (RT_REAL)0 || w > (RT_REAL)0))
    return 0;
  RT_REAL det = u + v + w;
  if (det == (RT_REAL)0 || !(det == det)) return 0;
  RT_REAL inv_det = (RT_REAL)1 / det;
  RT_REAL t = (u * inv_det) * (r->sz * az) + (v * inv_det) * (r->sz * bz) + (w * inv_det) * (r->sz * cz);
  if (!(t > r->tmin && t < hit->t)) return 0;
  hit->t = t;
  hit->u = v * inv_det;
  hit->v = w * inv_det;
  hit->prim_id = tri->prim_id;
  hit->tri_index = tri_index;
  return 1;
#endif
}

/// Starts an ordered walk at root; the root box is tested first.
RT_FN void rt_walk_begin(RtWalk* w, RT_GLOBAL const RtNode* nodes, uint root,
                         const RtRaySetup* r, RT_REAL tmax) {
  w->sp = 0;
  w->node = rt_box_entry(r, nodes + root, tmax) < RT_REAL_INF ? root : RT_WALK_DONE;
}

/// Pops the nearest pending node whose entry distance is still below tmax. On a GPU the entry
/// distance is recomputed: rt_box_entry's t0 does not depend on tmax, and the push saw t0 at
/// or before the box's exit, so "recomputed entry < tmax" is "pushed entry < tmax" and the
/// walk enters the same nodes in the same order.
RT_FN uint rt_walk_pop(RtWalk* w, RT_GLOBAL const RtNode* nodes, const RtRaySetup* r, RT_REAL tmax) {
  while (w->sp > 0) {
    w->sp--;
#ifdef RT_GPU
    if (rt_box_entry(r, nodes + w->stack[w->sp], tmax) < tmax) return w->stack[w->sp];
#else
    (void)nodes;
    (void)r;
    if (w->stack_t[w->sp] < tmax) return w->stack[w->sp];
#endif
  }
  return RT_WALK_DONE;
}

/// Advances the walk to the next leaf whose box the ray enters before tmax, visiting the
/// nearer child first. Returns the leaf's index, or RT_WALK_DONE. The leaf's primitives are
/// the caller's business: one walk serves the TLAS and the BLAS, closest and any hit.
RT_FN uint rt_walk_next(RtWalk* w, RT_GLOBAL const RtNode* nodes, const RtRaySetup* r,
                        RT_REAL tmax, uint* steps) {
  if (w->node == RT_WALK_POP) w->node = rt_walk_pop(w, nodes, r, tmax);
  while (w->node != RT_WALK_DONE) {
    RT_GLOBAL const RtNode* n = nodes + w->node;
    (*steps)++;
    if (n->count > 0) {
      uint leaf = w->node;
      w->node = RT_WALK_POP;
      return leaf;
    }
    uint near_id = n->left_first, far_id = n->left_first + 1;
    RT_REAL t_near = rt_box_entry(r, nodes + near_id, tmax);
    RT_REAL t_far = rt_box_entry(r, nodes + far_id, tmax);
    if (t_far < t_near) {
      RT_REAL ts = t_near;
      uint s = near_id;
      t_near = t_far;
      near_id = far_id;
      t_far = ts;
      far_id = s;
    }
    if (t_near == RT_REAL_INF) {
      w->node = rt_walk_pop(w, nodes, r, tmax);
    } else {
      w->node = near_id;
      if (t_far != RT_REAL_INF && w->sp < RT_MAX_DEPTH) {
        w->stack[w->sp] = far_id;
#ifndef RT_GPU
        w->stack_t[w->sp] = t_far;
#endif
        w->sp++;
      }
    }
  }
  return RT_WALK_DONE;
}

/// Walks one BLAS with a ray in its object space. any != 0 stops at the first hit.
/// Returns 1 when something was hit.
RT_FN int rt_blas_query(RtSceneView s, uint root, const RtRaySetup* r, RtHitR* hit, int any) {
  RtWalk w;
  int found = 0;
  rt_walk_begin(&w, s.nodes, root, r, hit->t);
  uint leaf;
  while ((leaf = rt_walk_next(&w, s.nodes, r, hit->t, &hit->steps)) != RT_WALK_DONE) {
    RT_GLOBAL const RtNode* n = s.nodes + leaf;
    for (uint i = 0; i < n->count; ++i) {
      if (rt_triangle(r, s.tris + n->left_first + i, n->left_first + i, hit)) {
        found = 1;
        if (any) return 1;
      }
    }
  }
  return found;
}

/// Moves a world ray into an instance's object space: o' = M o, d' = M d (no normalisation).
RT_FN RtRaySetup rt_instance_ray(RT_GLOBAL const RtInstance* in, RtVec o, RtVec d, RT_REAL tmin) {
  RtVec oo = rt_vec((RT_REAL)in->ofw0_x * o.x + (RT_REAL)in->ofw0_y * o.y +
                        (RT_REAL)in->ofw0_z * o.z + (RT_REAL)in->ofw0_w,
                    (RT_REAL)in->ofw1_x * o.x + (RT_REAL)in->ofw1_y * o.y +
                        (RT_REAL)in->ofw1_z * o.z + (RT_REAL)in->ofw1_w,
                    (RT_REAL)in->ofw2_x * o.x + (RT_REAL)in->ofw2_y * o.y +
                        (RT_REAL)in->ofw2_z * o.z + (RT_REAL)in->ofw2_w);
  RtVec od = rt_vec((RT_REAL)in->ofw0_x * d.x + (RT_REAL)in->ofw0_y * d.y + (RT_REAL)in->ofw0_z * d.z,
                    (RT_REAL)in->ofw1_x * d.x + (RT_REAL)in->ofw1_y * d.y + (RT_REAL)in->ofw1_z * d.z,
                    (RT_REAL)in->ofw2_x * d.x + (RT_REAL)in->ofw2_y * d.y + (RT_REAL)in->ofw2_z * d.z);
  return rt_setup(oo, od, tmin);
}

#ifndef RT_DEVICE
/// rt_instance_ray with the object_from_world rows given in double (m: 12 doubles, row-major):
/// the double tracer moves its rays with the scene's own matrices, so an instance placed far
/// from the origin keeps the digits a float matrix would lose.
RT_FN RtRaySetup rt_instance_ray_rows(const double* m, RtVec o, RtVec d, RT_REAL tmin) {
  RtVec oo = rt_vec((RT_REAL)m[0] * o.x + (RT_REAL)m[1] * o.y + (RT_REAL)m[2] * o.z + (RT_REAL)m[3],
                    (RT_REAL)m[4] * o.x + (RT_REAL)m[5] * o.y + (RT_REAL)m[6] * o.z + (RT_REAL)m[7],
                    (RT_REAL)m[8] * o.x + (RT_REAL)m[9] * o.y + (RT_REAL)m[10] * o.z + (RT_REAL)m[11]);
  RtVec od = rt_vec((RT_REAL)m[0] * d.x + (RT_REAL)m[1] * d.y + (RT_REAL)m[2] * d.z,
                    (RT_REAL)m[4] * d.x + (RT_REAL)m[5] * d.y + (RT_REAL)m[6] * d.z,
                    (RT_REAL)m[8] * d.x + (RT_REAL)m[9] * d.y + (RT_REAL)m[10] * d.z);
  return rt_setup(oo, od, tmin);
}
#endif

/// The world ray in the object space of the instance in `slot`: through the view's double
/// rows where it has them (the host's double tracer), else the instance record's floats.
RT_FN RtRaySetup rt_slot_ray(RtSceneView s, uint slot, RtVec o, RtVec d, RT_REAL tmin) {
#ifndef RT_DEVICE
  if (s.ofw_rows) return rt_instance_ray_rows(s.ofw_rows + 12 * slot, o, d, tmin);
#endif
  return rt_instance_ray(s.instances + slot, o, d, tmin);
}

/// Starts a query: a miss record whose t is the ray's tmax.
RT_FN RtHitR rt_hit_init(RT_REAL tmax) {
  RtHitR h;
  h.t = tmax;
  h.u = (RT_REAL)0;
  h.v = (RT_REAL)0;
  h.instance_id = RT_INVALID;
  h.prim_id = RT_INVALID;
  h.steps = 0;
  h.tri_index = RT_INVALID;
  h.instance_slot = RT_INVALID;
  return h;
}

/// Two-level query: TLAS walk, then for each instance leaf the ray in object space and its
/// BLAS walk. Returns 1 on a hit; hit->t is then the world-space t.
RT_FN int rt_query_tlas(RtSceneView s, RtVec o, RtVec d, RT_REAL tmin, RtHitR* hit, int any) {
  if (!rt_ray_valid(o, d, tmin, hit->t) || s.tlas_root == RT_INVALID) return 0;
  RtRaySetup wr = rt_setup(o, d, tmin);
  RtWalk w;
  int found = 0;
  rt_walk_begin(&w, s.tlas, s.tlas_root, &wr, hit->t);
  uint leaf;
  while ((leaf = rt_walk_next(&w, s.tlas, &wr, hit->t, &hit->steps)) != RT_WALK_DONE) {
    RT_GLOBAL const RtNode* n = s.tlas + leaf;
    for (uint i = 0; i < n->count; ++i) {
      RT_GLOBAL const RtInstance* in = s.instances + n->left_first + i;
      if (!RT_SEES(s, n->left_first + i)) continue;
      RtRaySetup orr = rt_slot_ray(s, n->left_first + i, o, d, tmin);
      if (rt_blas_query(s, in->node_offset, &orr, hit, any)) {
        hit->instance_id = in->instance_id;
        hit->instance_slot = n->left_first + i;
        found = 1;
        if (any) return 1;
      }
    }
  }
  return found;
}

/// Single-BLAS query for a scene of one identity instance: no TLAS walk, no transform.
RT_FN int rt_query_single(RtSceneView s, RtVec o, RtVec d, RT_REAL tmin, RtHitR* hit, int any) {
  if (!rt_ray_valid(o, d, tmin, hit->t)) return 0;
  if (!RT_SEES(s, 0)) return 0;
  RtRaySetup r = rt_setup(o, d, tmin);
  if (rt_blas_query(s, 0, &r, hit, any)) {
    hit->instance_id = 0;
    hit->instance_slot = 0;
    return 1;
  }
  return 0;
}

/// Adds a hit to an all-hits list, keeping the list's `cap` nearest in order. A hit equal to
/// a stored one (the same triangle reached through two leaves: spatial splits reference a
/// triangle more than once) is dropped; past cap such a twin may be counted twice, so a count
/// above cap is an upper bound, and a list with that much room holds and counts each hit once.
RT_FN void rt_list_add(RtHitList* l, RT_REAL t, RT_REAL u, RT_REAL v, uint instance_id, uint prim_id,
                       uint tri_index, uint slot) {
  uint n = l->count < l->cap ? l->count : l->cap;
  float tf = (float)t;
  uint p = n;
  while (p > 0) {
    RT_GLOBAL const RtHit* q = l->out + (p - 1u);
    if (!(tf < q->t || (tf == q->t && (instance_id < q->instance_id ||
                                       (instance_id == q->instance_id && prim_id < q->prim_id)))))
      break;
    p--;
  }
  if (p > 0) {
    RT_GLOBAL const RtHit* q = l->out + (p - 1u);
    if (tf == q->t && instance_id == q->instance_id && prim_id == q->prim_id) return;
  }
  l->count++;
  if (p >= l->cap) return;
  for (uint j = n < l->cap ? n : l->cap - 1u; j > p; --j) l->out[j] = l->out[j - 1u];
  RtHit h;
  h.t = tf;
  h.u = (float)u;
  h.v = (float)v;
  h.instance_id = instance_id;
  h.prim_id = prim_id;
  h.steps = 0;
  h.tri_index = tri_index;
  h.instance_slot = slot;
  l->out[p] = h;
}

/// Every hit with tmin < t < tmax of one BLAS (a ray in its object space) into the list.
RT_FN void rt_blas_all(RtSceneView s, uint root, const RtRaySetup* r, RT_REAL tmax, uint instance_id, uint slot,
                       RtHitList* l, uint* steps) {
  RtWalk w;
  rt_walk_begin(&w, s.nodes, root, r, tmax);
  uint leaf;
  while ((leaf = rt_walk_next(&w, s.nodes, r, tmax, steps)) != RT_WALK_DONE) {
    RT_GLOBAL const RtNode* n = s.nodes + leaf;
    for (uint i = 0; i < n->count; ++i) {
      RtHitR h = rt_hit_init(tmax);
      if (rt_triangle(r, s.tris + n->left_first + i, n->left_first + i, &h))
        rt_list_add(l, h.t, h.u, h.v, instance_id, h.prim_id, h.tri_index, slot);
    }
  }
}

/// All-hits query: every triangle the ray crosses with tmin < t < tmax, each one once (two
/// triangles that share the edge or vertex a ray goes through are two hits), into the list.
/// single: the scene is one identity instance. Returns the number of hits.
RT_FN uint rt_query_all(RtSceneView s, int single, RtVec o, RtVec d, RT_REAL tmin, RT_REAL tmax, RtHitList* l) {
  uint steps = 0;
  if (!rt_ray_valid(o, d, tmin, tmax)) return l->count;
  if (single) {
    RtRaySetup r = rt_setup(o, d, tmin);
    if (RT_SEES(s, 0)) rt_blas_all(s, 0, &r, tmax, 0, 0, l, &steps);
    return l->count;
  }
  if (s.tlas_root == RT_INVALID) return l->count;
  RtRaySetup wr = rt_setup(o, d, tmin);
  RtWalk w;
  rt_walk_begin(&w, s.tlas, s.tlas_root, &wr, tmax);
  uint leaf;
  while ((leaf = rt_walk_next(&w, s.tlas, &wr, tmax, &steps)) != RT_WALK_DONE) {
    RT_GLOBAL const RtNode* n = s.tlas + leaf;
    for (uint i = 0; i < n->count; ++i) {
      uint slot = n->left_first + i;
      if (!RT_SEES(s, slot)) continue;
      RT_GLOBAL const RtInstance* in = s.instances + slot;
      RtRaySetup orr = rt_slot_ray(s, slot, o, d, tmin);
      rt_blas_all(s, in->node_offset, &orr, tmax, in->instance_id, slot, l, &steps);
    }
  }
  return l->count;
}
