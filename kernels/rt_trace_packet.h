/// The packet walk: eight rays that share an octant and Woop's axis permutation walk the wide
/// BVH together, one ray per vector lane, in the SIMD subset of rt_simd.h. Include after
/// rt_trace_wide.h (RT_REAL float, the plain RtWideNode layout).
///
/// Method: an active mask per packet (Wald et al., "Interactive rendering with coherent ray
/// tracing", 2001, and the hybrid mode of Embree's BVH8), chosen over ranged traversal and a
/// frustum test because it keeps each lane's walk the single-ray walk's: a node is entered by a
/// lane exactly when rt_wide_next would enter it for that ray, in the same order, with the
/// same tmax, so every lane's t, u, v, triangle, instance and step count are bit for bit the
/// single-ray answer (ties included). Per node, each child box is slab-tested against the
/// eight rays (rt_wide_slabs' arithmetic per lane); children hit by any active lane are taken
/// in the shared octant's order row; the first is entered at once and the others pushed with
/// their lane masks and per-lane entry distances. A lane whose own first child (the single-ray
/// walk goes on into it without the stack) was pushed behind another lane's gets the entry
/// distance -inf there, so the pop test (entry < tmax) never drops it where rt_wide_next would
/// not have tested. Leaves test each triangle of a packet against the eight rays
/// (rt_packet's arithmetic per lane). Any-hit lanes retire at their first hit.

/* Lanes of a packet: RT_PKW rays (8 or 16, rt_types.h), in rt_pkf / rt_pki vectors. */
#if RT_PKW == 16
#define rt_pkf rt_float16
#define rt_pki rt_int16
#define rt_pk_splat rt_splat16
#define rt_pk_isplat rt_isplat16
#define rt_pk_bits rt_bits16
#define rt_pk_load rt_load16f
#define rt_pk_store RT_STORE16
#define RT_PK_SELECT RT_SELECT16
#define RT_PK_POW2 rt_iset16(1, 2, 4, 8, 16, 32, 64, 128, 256, 512, 1024, 2048, 4096, 8192, 16384, 32768)
#else
#define rt_pkf rt_float8
#define rt_pki rt_int8
#define rt_pk_splat rt_splat8
#define rt_pk_isplat rt_isplat8
#define rt_pk_bits rt_bits8
#define rt_pk_load rt_load8f
#define rt_pk_store RT_STORE8
#define RT_PK_SELECT RT_SELECT8
#define RT_PK_POW2 rt_iset8(1, 2, 4, 8, 16, 32, 64, 128)
#endif
#ifndef RT_PK_LEAF_SWITCH
#define RT_PK_LEAF_SWITCH 3
#endif
#ifndef RT_PK_SWITCH
#define RT_PK_SWITCH 2
#endif
/// A lane's value of a vector field (OpenCL C has no run-time vector subscripts).
#define RT_LANE(v, i) (((const float*)&(v))[(i)])
#define RT_GLANE(v, i) (((RT_GLOBAL const float*)&(v))[(i)])

/// Eight rays in one space, lanes of the shared RtRaySetup fields; the axis permutation, the
/// near-plane choice and the order row are the packet's (every lane has the same key).
typedef struct RtPk {
  rt_pkf o_x, o_y, o_z;    /* origins */
  rt_pkf d_x, d_y, d_z;    /* directions */
  rt_pkf id_x, id_y, id_z; /* 1 / direction */
  rt_pkf ok_x, ok_y, ok_z; /* origins in Woop's permutation: o[kx], o[ky], o[kz] */
  rt_pkf sx, sy, sz;       /* Woop's shear */
  rt_pkf tmin;
  int kx, ky, kz;
  int neg_x, neg_y, neg_z;
  int order_shift, order_back;
} RtPk;

/// Rays of a packet's lanes as they come (one space): origins, directions, tmin.
typedef struct RtPkRays {
  rt_pkf o_x, o_y, o_z, d_x, d_y, d_z, tmin;
} RtPkRays;

/// Per-lane closest-hit state of a packet.
typedef struct RtPkHit {
  rt_pkf t, u, v;
  rt_pki prim_id, tri_index, steps;
} RtPkHit;

/// The packet walk's stack: node or leaf start, leaf size (0: inner), lanes, their entry t.
typedef struct RtPkWalk {
  uint sp;
  uint node[RT_WIDE_STACK];
  uint count[RT_WIDE_STACK];
  uint lanes[RT_WIDE_STACK];
  rt_pkf t[RT_WIDE_STACK];
} RtPkWalk;

/// Lane mask (-1 / 0 per lane) from lane bits.
RT_FN rt_pki rt_pk_mask(uint bits) {
  return (rt_pk_isplat((int)bits) & RT_PK_POW2) != rt_pk_isplat(0);
}

/// m ? -x : x per lane: |x| for comparisons (-0 and +0 compare equal either way).
RT_FN rt_pkf rt_pk_abs(rt_pkf x) { return RT_PK_SELECT(x, -x, x < rt_pk_splat(0.0f)); }

/// Field `axis` (0, 1, 2) of three lane vectors.
RT_FN rt_pkf rt_pk_axis(rt_pkf x, rt_pkf y, rt_pkf z, int axis) { return axis == 0 ? x : (axis == 1 ? y : z); }

/// Sets up a packet from rays r in the lanes `lanes` (valid rays): rt_setup's numbers per lane
/// (the same quotients, in vectors). The lanes that share the lowest lane's key walk as one
/// packet: Woop's permutation (kz, and the swap of kx and ky for d[kz] < 0), the near planes
/// (1 / d < 0) and the octant of the order row (d < 0; they differ only for a -0 component).
/// Returns those lanes; the others need rt_setup of their own.
RT_HOT uint rt_pk_setup(const RtPkRays* r, uint lanes, RtPk* p) {
  const rt_pkf zero = rt_pk_splat(0.0f), one = rt_pk_splat(1.0f);
  uint lead = rt_ctz(lanes);
  rt_pkf ax = rt_pk_abs(r->d_x), ay = rt_pk_abs(r->d_y), az = rt_pk_abs(r->d_z);
  rt_pki z0 = (ax >= ay) & (ax >= az), z1 = ~z0 & (ay >= az), z2 = ~z0 & ~z1;
  uint b0 = rt_pk_bits(z0), b1 = rt_pk_bits(z1);
  int kz = ((b0 >> lead) & 1u) ? 0 : (((b1 >> lead) & 1u) ? 1 : 2);
  int kx = kz == 2 ? 0 : kz + 1;
  int ky = kx == 2 ? 0 : kx + 1;
  rt_pkf dz = rt_pk_axis(r->d_x, r->d_y, r->d_z, kz);
  if (RT_LANE(dz, lead) < 0.0f) {
    int k = kx;
    kx = ky;
    ky = k;
  }
  p->id_x = one / r->d_x;
  p->id_y = one / r->d_y;
  p->id_z = one / r->d_z;
  uint nx = rt_pk_bits(p->id_x < zero), ny = rt_pk_bits(p->id_y < zero), nz = rt_pk_bits(p->id_z < zero);
  uint sx = rt_pk_bits(r->d_x < zero), sy = rt_pk_bits(r->d_y < zero), sz = rt_pk_bits(r->d_z < zero);
  uint all = (1u << RT_PKW) - 1u;
  /* lanes whose bit of x equals the lead's */
#define RT_PK_SAME(x) ((((x) >> lead) & 1u) ? (x) : (~(x) & all))
  uint kzb = kz == 0 ? b0 : (kz == 1 ? b1 : rt_pk_bits(z2));
  uint group = lanes & kzb & RT_PK_SAME(nx) & RT_PK_SAME(ny) & RT_PK_SAME(nz) & RT_PK_SAME(sx) &
               RT_PK_SAME(sy) & RT_PK_SAME(sz);
#undef RT_PK_SAME
  p->o_x = r->o_x;
  p->o_y = r->o_y;
  p->o_z = r->o_z;
  p->d_x = r->d_x;
  p->d_y = r->d_y;
  p->d_z = r->d_z;
  p->tmin = r->tmin;
  p->ok_x = rt_pk_axis(r->o_x, r->o_y, r->o_z, kx);
  p->ok_y = rt_pk_axis(r->o_x, r->o_y, r->o_z, ky);
  p->ok_z = rt_pk_axis(r->o_x, r->o_y, r->o_z, kz);
  p->sx = rt_pk_axis(r->d_x, r->d_y, r->d_z, kx) / dz;
  p->sy = rt_pk_axis(r->d_x, r->d_y, r->d_z, ky) / dz;
  p->sz = rt_pk_axis(p->id_x, p->id_y, p->id_z, kz);
  p->kx = kx;
  p->ky = ky;
  p->kz = kz;
  p->neg_x = (int)((nx >> lead) & 1u);
  p->neg_y = (int)((ny >> lead) & 1u);
  p->neg_z = (int)((nz >> lead) & 1u);
  /* the order row of rt_wide_ray */
  int bx = (int)((sx >> lead) & 1u), by = (int)((sy >> lead) & 1u), bz = (int)((sz >> lead) & 1u);
  p->order_back = bx;
  p->order_shift = (int)RT_ORDER_SHIFT + 3 * ((by ^ bx) + 2 * (bz ^ bx));
  return group;
}

/// Lane l of a packet (l in its group) as a single-ray setup: rt_setup's fields.
RT_FN RtRaySetup rt_pk_lane(const RtPk* p, uint l) {
  RtRaySetup r;
  r.o = rt_vec(RT_LANE(p->o_x, l), RT_LANE(p->o_y, l), RT_LANE(p->o_z, l));
  r.d = rt_vec(RT_LANE(p->d_x, l), RT_LANE(p->d_y, l), RT_LANE(p->d_z, l));
  r.inv_d = rt_vec(RT_LANE(p->id_x, l), RT_LANE(p->id_y, l), RT_LANE(p->id_z, l));
  r.kx = p->kx;
  r.ky = p->ky;
  r.kz = p->kz;
  r.sx = RT_LANE(p->sx, l);
  r.sy = RT_LANE(p->sy, l);
  r.sz = RT_LANE(p->sz, l);
  r.tmin = RT_LANE(p->tmin, l);
  return r;
}

/// Lane l of a packet's rays as they come.
RT_FN void rt_pk_ray(const RtPkRays* r, uint l, RtVec* o, RtVec* d, float* tmin) {
  *o = rt_vec(RT_LANE(r->o_x, l), RT_LANE(r->o_y, l), RT_LANE(r->o_z, l));
  *d = rt_vec(RT_LANE(r->d_x, l), RT_LANE(r->d_y, l), RT_LANE(r->d_z, l));
  *tmin = RT_LANE(r->tmin, l);
}

/// The packet's rays in an instance's object space (rt_instance_ray's arithmetic per lane).
RT_HOT RtPkRays rt_pk_instance(RT_GLOBAL const RtInstance* in, const RtPkRays* r) {
  RtPkRays o;
#define RT_PK_ROW(a, b, c, x, y, z) (rt_pk_splat(a) * (x) + rt_pk_splat(b) * (y) + rt_pk_splat(c) * (z))
  o.o_x = RT_PK_ROW(in->ofw0_x, in->ofw0_y, in->ofw0_z, r->o_x, r->o_y, r->o_z) + rt_pk_splat(in->ofw0_w);
  o.o_y = RT_PK_ROW(in->ofw1_x, in->ofw1_y, in->ofw1_z, r->o_x, r->o_y, r->o_z) + rt_pk_splat(in->ofw1_w);
  o.o_z = RT_PK_ROW(in->ofw2_x, in->ofw2_y, in->ofw2_z, r->o_x, r->o_y, r->o_z) + rt_pk_splat(in->ofw2_w);
  o.d_x = RT_PK_ROW(in->ofw0_x, in->ofw0_y, in->ofw0_z, r->d_x, r->d_y, r->d_z);
  o.d_y = RT_PK_ROW(in->ofw1_x, in->ofw1_y, in->ofw1_z, r->d_x, r->d_y, r->d_z);
  o.d_z = RT_PK_ROW(in->ofw2_x, in->ofw2_y, in->ofw2_z, r->d_x, r->d_y, r->d_z);
#undef RT_PK_ROW
  o.tmin = r->tmin;
  return o;
}

/// Slab test of a node's eight children against the packet's active lanes: for each child
/// slot the lanes that enter it within [tmin, tmax] and their entry distances, each lane's
/// numbers those of rt_wide_slabs for its ray. With more active lanes than children in use,
/// each child is tested against the eight rays; with fewer, each active ray against the eight
/// children (rt_wide_slabs itself), whichever takes fewer vector tests. Returns the slots some
/// active lane enters.
RT_HOT uint rt_pk_node(const RtPk* p, RT_GLOBAL const RtWideNode* n, rt_pkf tmax, uint act, uint* lanes,
                      rt_pkf* entry) {
  uint used = rt_bits8(rt_load8u(n->child) != rt_isplat8((int)RT_INVALID));
  uint any = 0;
  for (uint i = 0; i < RT_WIDTH; ++i) lanes[i] = 0;
  if (rt_popcount(act) <= RT_PK_SWITCH) {
    RtWideRay w;
    w.neg_x = p->neg_x;
    w.neg_y = p->neg_y;
    w.neg_z = p->neg_z;
    float ent[RT_WIDTH][RT_PKW];
    uint rest = act;
    while (rest) {
      uint l = rt_ctz(rest);
      rest &= rest - 1u;
      w.o_x = rt_splat8(RT_LANE(p->o_x, l));
      w.o_y = rt_splat8(RT_LANE(p->o_y, l));
      w.o_z = rt_splat8(RT_LANE(p->o_z, l));
      w.id_x = rt_splat8(RT_LANE(p->id_x, l));
      w.id_y = rt_splat8(RT_LANE(p->id_y, l));
      w.id_z = rt_splat8(RT_LANE(p->id_z, l));
      rt_float8 e;
      uint bits = rt_wide_boxes(&w, n, RT_LANE(p->tmin, l), RT_LANE(tmax, l), &e) & used;
      if (bits == 0) continue;
      float el[RT_WIDTH];
      RT_STORE8(e, el);
      uint fresh = bits & ~any;
      any |= bits;
      while (fresh) {  /* a child's first entering lane: the other lanes' entries defined (+inf) */
        uint c = rt_ctz(fresh);
        fresh &= fresh - 1u;
        const rt_pkf inf = rt_pk_splat(RT_REAL_INF);
        rt_pk_store(inf, ent[c]);
      }
      while (bits) {
        uint c = rt_ctz(bits);
        bits &= bits - 1u;
        lanes[c] |= 1u << l;
        ent[c][l] = el[c];
      }
    }
    uint hit = any;
    while (hit) {
      uint c = rt_ctz(hit);
      hit &= hit - 1u;
      entry[c] = rt_pk_load(ent[c]);
    }
    return any;
  }
#ifdef RT_PLAIN_SLAB
  const float widen = 1.0f;
#else
  const float widen = 1.0f + 2.0f * (3.0f * RT_REAL_EPS) / (1.0f - 3.0f * RT_REAL_EPS);
#endif
  const rt_pkf wv = rt_pk_splat(widen);
  RT_GLOBAL const float* near_x = (RT_GLOBAL const float*)(p->neg_x ? &n->max_x : &n->min_x);
  RT_GLOBAL const float* far_x = (RT_GLOBAL const float*)(p->neg_x ? &n->min_x : &n->max_x);
  RT_GLOBAL const float* near_y = (RT_GLOBAL const float*)(p->neg_y ? &n->max_y : &n->min_y);
  RT_GLOBAL const float* far_y = (RT_GLOBAL const float*)(p->neg_y ? &n->min_y : &n->max_y);
  RT_GLOBAL const float* near_z = (RT_GLOBAL const float*)(p->neg_z ? &n->max_z : &n->min_z);
  RT_GLOBAL const float* far_z = (RT_GLOBAL const float*)(p->neg_z ? &n->min_z : &n->max_z);
  while (used) {
    uint i = rt_ctz(used);
    used &= used - 1u;
    rt_pkf t0 = p->tmin, t1 = tmax, a, b;
    a = (rt_pk_splat(near_x[i]) - p->o_x) * p->id_x;
    b = (rt_pk_splat(far_x[i]) - p->o_x) * p->id_x * wv;
    t0 = RT_PK_SELECT(t0, a, a > t0);
    t1 = RT_PK_SELECT(t1, b, b < t1);
    a = (rt_pk_splat(near_y[i]) - p->o_y) * p->id_y;
    b = (rt_pk_splat(far_y[i]) - p->o_y) * p->id_y * wv;
    t0 = RT_PK_SELECT(t0, a, a > t0);
    t1 = RT_PK_SELECT(t1, b, b < t1);
    a = (rt_pk_splat(near_z[i]) - p->o_z) * p->id_z;
    b = (rt_pk_splat(far_z[i]) - p->o_z) * p->id_z * wv;
    t0 = RT_PK_SELECT(t0, a, a > t0);
    t1 = RT_PK_SELECT(t1, b, b < t1);
    uint l = rt_pk_bits(t0 <= t1) & act;
    lanes[i] = l;
    entry[i] = t0;
    any |= l ? (1u << i) : 0u;
  }
  return any;
}

/// Writes a pending child into stack entry j.
RT_HOT void rt_pk_put(RtPkWalk* k, uint j, uint node, uint meta, uint lanes, rt_pkf t) {
  k->node[j] = node;
  k->count[j] = meta & RT_LEAF_MASK;
  k->lanes[j] = lanes;
  k->t[j] = t;
}

RT_FN void rt_pk_begin(RtPkWalk* k, uint root, uint lanes) {
  k->sp = 1;
  k->node[0] = root;
  k->count[0] = 0;
  k->lanes[0] = lanes;
  k->t[0] = rt_pk_splat(-RT_REAL_INF);
}

/// Advances the packet walk to the next leaf some lane enters before its tmax; its start,
/// size and lanes go to *first, *count and *lanes. Returns 0 when the walk is done.
RT_HOT int rt_pk_next(RtPkWalk* k, RT_GLOBAL const RtWideNode* nodes, const RtPk* p, rt_pkf tmax, int ordered,
                     rt_pki* steps, uint* first, uint* count, uint* lanes) {
  const rt_pkf ninf = rt_pk_splat(-RT_REAL_INF);
  while (k->sp > 0) {
    k->sp--;
    uint act = k->lanes[k->sp] & rt_pk_bits(k->t[k->sp] < tmax);
    if (act == 0) continue;
    uint node = k->node[k->sp], c = k->count[k->sp];
    while (c == 0) {
      RT_GLOBAL const RtWideNode* n = nodes + node;
      *steps = *steps - rt_pk_mask(act); /* -1 per active lane */
      uint cl[RT_WIDTH];
      rt_pkf ce[RT_WIDTH];
      uint bits = rt_pk_node(p, n, tmax, act, cl, ce);
      if (bits == 0) {
        act = 0;
        break;
      }
      if ((bits & (bits - 1u)) == 0) {
        uint i = rt_ctz(bits);
        node = n->child[i];
        c = n->meta[i] & RT_LEAF_MASK;
        act = cl[i];
        continue;
      }
      int slot[RT_WIDTH];
      bits = rt_wide_order(n->meta, p->order_shift, p->order_back, ordered, bits, slot);
      uint r = rt_ctz(bits);
      bits &= bits - 1u;
      uint i = (uint)slot[r];
      /* lanes whose first child (in rank order) is a later one enter it unconditionally, as
         rt_wide_next does: their pushed entry distance is -inf */
      uint claimed = cl[i];
      uint j = k->sp + rt_popcount(bits);
      uint top = j;
      uint rest = bits;
      while (rest) {
        r = rt_ctz(rest);
        rest &= rest - 1u;
        uint s = (uint)slot[r];
        uint fresh = cl[s] & ~claimed;
        claimed |= cl[s];
        rt_pkf e = fresh ? RT_PK_SELECT(ce[s], ninf, rt_pk_mask(fresh)) : ce[s];
        rt_pk_put(k, --j, n->child[s], n->meta[s], cl[s], e);
      }
      k->sp = top;
      node = n->child[i];
      c = n->meta[i] & RT_LEAF_MASK;
      act = cl[i];
    }
    if (c > 0 && act != 0) {
      *first = node;
      *count = c;
      *lanes = act;
      return 1;
    }
  }
  return 0;
}

/// Watertight test of a triangle packet's triangles against the packet's active lanes
/// (rt_packet per lane: nearest hit, the lowest triangle on ties). Returns the lanes it
/// updated; any != 0 sets their t to -inf (retired).
RT_HOT uint rt_pk_tris(const RtPk* p, RT_GLOBAL const RtTriPacket* q, RtPkHit* h, uint act, int any) {
  const int kx = p->kx, ky = p->ky, kz = p->kz;
  const rt_pkf zero = rt_pk_splat(0.0f);
  rt_pki actm = rt_pk_mask(act);
  uint found = 0;
  for (uint j = 0; j < RT_PACKET; ++j) {
    if (q->prim_id[j] == RT_INVALID) continue; /* an unused lane: a zero triangle, never hit */
    rt_pkf az = rt_pk_splat(RT_GLANE(q->v0[kz], j)) - p->ok_z;
    rt_pkf bz = rt_pk_splat(RT_GLANE(q->v1[kz], j)) - p->ok_z;
    rt_pkf cz = rt_pk_splat(RT_GLANE(q->v2[kz], j)) - p->ok_z;
    rt_pkf ax = (rt_pk_splat(RT_GLANE(q->v0[kx], j)) - p->ok_x) - p->sx * az;
    rt_pkf ay = (rt_pk_splat(RT_GLANE(q->v0[ky], j)) - p->ok_y) - p->sy * az;
    rt_pkf bx = (rt_pk_splat(RT_GLANE(q->v1[kx], j)) - p->ok_x) - p->sx * bz;
    rt_pkf by = (rt_pk_splat(RT_GLANE(q->v1[ky], j)) - p->ok_y) - p->sy * bz;
    rt_pkf cx = (rt_pk_splat(RT_GLANE(q->v2[kx], j)) - p->ok_x) - p->sx * cz;
    rt_pkf cy = (rt_pk_splat(RT_GLANE(q->v2[ky], j)) - p->ok_y) - p->sy * cz;
    rt_pkf u = cx * by - cy * bx;
    rt_pkf v = ax * cy - ay * cx;
    rt_pkf w = bx * ay - by * ax;
    rt_pki outside = ((u < zero) | (v < zero) | (w < zero)) & ((u > zero) | (v > zero) | (w > zero));
    rt_pkf det = u + v + w;
    rt_pkf inv_det = rt_pk_splat(1.0f) / det;
    rt_pkf t = (u * inv_det) * (p->sz * az) + (v * inv_det) * (p->sz * bz) + (w * inv_det) * (p->sz * cz);
    rt_pki ok = actm & ~outside & (det != zero) & (det == det) & (t > p->tmin) & (t < h->t);
    uint bits = rt_pk_bits(ok);
    if (bits == 0) continue;
    found |= bits;
    if (any) {
      h->t = RT_PK_SELECT(h->t, rt_pk_splat(-RT_REAL_INF), ok);
      actm = actm & ~ok;
      act &= ~bits;
      if (act == 0) break;
      continue;
    }
    h->t = RT_PK_SELECT(h->t, t, ok);
    h->u = RT_PK_SELECT(h->u, v * inv_det, ok);
    h->v = RT_PK_SELECT(h->v, w * inv_det, ok);
    h->prim_id = RT_PK_SELECT(h->prim_id, rt_pk_isplat((int)q->prim_id[j]), ok);
    h->tri_index = RT_PK_SELECT(h->tri_index, rt_pk_isplat((int)q->tri_index[j]), ok);
  }
  return found;
}

/// A lane of a packet's hit state as a single-ray hit record, and back.
RT_FN RtHitR rt_pk_get(const RtPkHit* h, uint i) {
  RtHitR r = rt_hit_init(RT_LANE(h->t, i));
  r.u = RT_LANE(h->u, i);
  r.v = RT_LANE(h->v, i);
  r.prim_id = ((const uint*)&h->prim_id)[i];
  r.tri_index = ((const uint*)&h->tri_index)[i];
  r.steps = ((const uint*)&h->steps)[i];
  return r;
}
RT_FN void rt_pk_set(RtPkHit* h, uint i, const RtHitR* r) {
  ((float*)&h->t)[i] = r->t;
  ((float*)&h->u)[i] = r->u;
  ((float*)&h->v)[i] = r->v;
  ((uint*)&h->prim_id)[i] = r->prim_id;
  ((uint*)&h->tri_index)[i] = r->tri_index;
  ((uint*)&h->steps)[i] = r->steps;
}

/// The triangles of a leaf (packets first .. first + count) against the active lanes: each
/// packet against the eight rays when more than RT_PK_LEAF_SWITCH lanes are active, else each
/// active ray against the packets (rt_packet, four triangles a vector). Returns the lanes that
/// found a hit; in any-hit queries their t becomes -inf (retired).
RT_HOT uint rt_pk_leaf(RtWideView s, const RtPk* p, uint first, uint count, uint act, RtPkHit* h, int any) {
  uint found = 0;
  if (rt_popcount(act) > RT_PK_LEAF_SWITCH) {
    for (uint i = 0; i < count && act != 0; ++i) {
      uint f = rt_pk_tris(p, s.packets + first + i, h, act, any);
      found |= f;
      if (any) act &= ~f;
    }
    return found;
  }
  while (act) {
    uint l = rt_ctz(act);
    act &= act - 1u;
    RtHitR one = rt_pk_get(h, l);
    RtRaySetup r = rt_pk_lane(p, l);
    int hit = 0;
    for (uint i = 0; i < count; ++i) {
      if (rt_packet(&r, s.packets + first + i, &one, any)) {
        hit = 1;
        if (any) break;
      }
    }
    if (!hit) continue;
    found |= 1u << l;
    if (any) {
      ((float*)&h->t)[l] = -RT_REAL_INF;
    } else {
      rt_pk_set(h, l, &one);
    }
  }
  return found;
}

/// Walks one wide BLAS with a packet in its object space. Returns the lanes that found a hit.
RT_HOT uint rt_pk_blas(RtWideView s, uint root, const RtPk* p, uint lanes, RtPkHit* h, int any) {
  RtPkWalk k;
  rt_pk_begin(&k, root, lanes);
  uint first, count, act, found = 0;
  while (rt_pk_next(&k, s.nodes, p, h->t, !any, &h->steps, &first, &count, &act))
    found |= rt_pk_leaf(s, p, first, count, act, h, any);
  return found;
}

/// Lane i of a packet traced on its own by the single-ray walk: through the BLAS at `root` (r in
/// its space), or with root RT_INVALID the two-level query (the hit's instance id and slot into
/// inst[i], slot[i]). The lane's record stays in h (t = -inf once an any-hit query hits).
/// Returns the lane's bit on a hit, else 0.
RT_HOT uint rt_pk_alone(RtWideView s, uint root, const RtPkRays* r, uint i, RtPkHit* h, int any, uint* inst,
                        uint* slot) {
  RtVec o, d;
  float tmin;
  rt_pk_ray(r, i, &o, &d, &tmin);
  RtHitR one = rt_pk_get(h, i);
  int hit;
  if (root != RT_INVALID) {
    RtRaySetup q = rt_setup(o, d, tmin);
    hit = rt_wide_blas(s, root, &q, &one, any);
  } else {
    hit = rt_wide_query_tlas(s, o, d, tmin, &one, any);
    if (hit) {
      inst[i] = one.instance_id;
      slot[i] = one.instance_slot;
    }
  }
  if (hit && any) one.t = -RT_REAL_INF;
  rt_pk_set(h, i, &one);
  return hit ? 1u << i : 0u;
}

/// Traces a packet's rays (one space; the valid ones in `lanes`) through one wide BLAS: the
/// lanes that share the lowest lane's key as a packet, the others one by one (rt_wide_blas).
/// Returns the lanes that found a hit.
RT_HOT uint rt_pk_blas_rays(RtWideView s, uint root, const RtPkRays* r, uint lanes, RtPkHit* h, int any) {
  RtPk p;
  uint group = rt_pk_setup(r, lanes, &p), found = 0;
  uint rest = lanes & ~group;
  if (rt_popcount(group) > 1) {
    found = rt_pk_blas(s, root, &p, group, h, any);
  } else {
    rest = lanes;
  }
  while (rest) {
    uint i = rt_ctz(rest);
    rest &= rest - 1u;
    found |= rt_pk_alone(s, root, r, i, h, any, 0, 0);
  }
  return found;
}

/// Two-level packet query over the wide TLAS (rt_wide_query_tlas per lane): world rays r, the
/// valid ones in `lanes`, tmax in h->t; instance ids and slots of the hits go to inst[] and
/// slot[]. Lanes that do not share the lowest lane's key walk the TLAS one by one. Returns
/// the lanes that found a hit.
RT_HOT uint rt_pk_query_tlas(RtWideView s, const RtPkRays* r, uint lanes, RtPkHit* h, uint* inst, uint* slot,
                            int any) {
  RtPk p;
  uint group = rt_pk_setup(r, lanes, &p), found = 0;
  uint rest = lanes & ~group;
  RtPkWalk k;
  rt_pk_begin(&k, s.tlas_root, group);
  uint first, count, act;
  while (rt_pk_next(&k, s.tlas, &p, h->t, !any, &h->steps, &first, &count, &act)) {
    for (uint i = 0; i < count && act != 0; ++i) {
      if (!RT_SEES(s, first + i)) continue;
      RT_GLOBAL const RtInstance* in = s.instances + first + i;
      RtPkRays orays = rt_pk_instance(in, r);
      uint f = rt_pk_blas_rays(s, in->wide_root, &orays, act, h, any);
      found |= f;
      while (f) {
        uint l = rt_ctz(f);
        f &= f - 1u;
        inst[l] = in->instance_id;
        slot[l] = first + i;
      }
      if (any) act &= ~found;
    }
  }
  while (rest) {
    uint i = rt_ctz(rest);
    rest &= rest - 1u;
    found |= rt_pk_alone(s, RT_INVALID, r, i, h, any, inst, slot);
  }
  return found;
}

/// Traces rays[0 .. n) (n <= RT_PKW consecutive rays) as one packet and writes their hit
/// records (closest hit: the single-ray query's RtHit, bit for bit) or occlusion bytes (any).
/// single: the scene is one identity instance (no TLAS walk).
RT_HOT void rt_pk_trace(RtWideView s, int single, RT_GLOBAL const RtRay* rays, uint n, RT_GLOBAL RtHit* hits,
                        RT_GLOBAL uchar_t* occ, int any) {
  float f[8][RT_PKW]; /* o_x, o_y, o_z, d_x, d_y, d_z, tmin, tmax per lane */
  uint lanes = 0, inst[RT_PKW], slot[RT_PKW];
  for (uint i = 0; i < RT_PKW; ++i) {
    RT_GLOBAL const RtRay* q = rays + (i < n ? i : 0);
    RtRay r = *q;
    f[0][i] = r.o_x;
    f[1][i] = r.o_y;
    f[2][i] = r.o_z;
    f[3][i] = r.d_x;
    f[4][i] = r.d_y;
    f[5][i] = r.d_z;
    f[6][i] = r.tmin;
    f[7][i] = r.tmax;
    inst[i] = RT_INVALID;
    slot[i] = RT_INVALID;
    if (i < n && rt_ray_valid(rt_vec(r.o_x, r.o_y, r.o_z), rt_vec(r.d_x, r.d_y, r.d_z), r.tmin, r.tmax))
      lanes |= 1u << i;
  }
  RtPkRays r;
  r.o_x = rt_pk_load(f[0]);
  r.o_y = rt_pk_load(f[1]);
  r.o_z = rt_pk_load(f[2]);
  r.d_x = rt_pk_load(f[3]);
  r.d_y = rt_pk_load(f[4]);
  r.d_z = rt_pk_load(f[5]);
  r.tmin = rt_pk_load(f[6]);
  RtPkHit h;
  h.t = rt_pk_load(f[7]);
  h.u = rt_pk_splat(0.0f);
  h.v = h.u;
  h.prim_id = rt_pk_isplat((int)RT_INVALID);
  h.tri_index = h.prim_id;
  h.steps = rt_pk_isplat(0);
  uint found = 0;
  if (lanes != 0) {
    if (single) {
      found = RT_SEES(s, 0) ? rt_pk_blas_rays(s, 0, &r, lanes, &h, any) : 0u;
      for (uint i = 0; i < RT_PKW; ++i) {
        inst[i] = ((found >> i) & 1u) ? 0u : RT_INVALID;
        slot[i] = inst[i];
      }
    } else if (s.tlas_root != RT_INVALID) {
      found = rt_pk_query_tlas(s, &r, lanes, &h, inst, slot, any);
    }
  }
  for (uint i = 0; i < n; ++i) {
    uint hit = (found >> i) & 1u;
    if (any) {
      occ[i] = (uchar_t)hit;
      continue;
    }
    RT_GLOBAL RtHit* out = hits + i;
    if (hit) {
      out->t = RT_LANE(h.t, i);
      out->u = RT_LANE(h.u, i);
      out->v = RT_LANE(h.v, i);
      out->instance_id = inst[i];
      out->prim_id = ((const uint*)&h.prim_id)[i];
    } else {
      out->t = RT_REAL_INF;
      out->u = 0.0f;
      out->v = 0.0f;
      out->instance_id = RT_INVALID;
      out->prim_id = RT_INVALID;
    }
    out->steps = ((const uint*)&h.steps)[i];
    out->tri_index = ((const uint*)&h.tri_index)[i];
    out->instance_slot = slot[i];
  }
}
