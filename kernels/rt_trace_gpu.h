/// The wide walk shaped for GPUs (RT_GPU): the same nodes, order and answers as rt_wide_next,
/// in scalar registers and a short stack, over plain wide nodes or (RT_QUANT) compressed ones.
/// rt_trace_wide.h includes it, after rt_wide_next, and its queries then take this walk.
///
/// A GPU runs one ray per work-item, so the eight children's boxes are tested one after the
/// other in scalars (each test rt_wide_slabs' arithmetic for that lane, a compressed box
/// decoded with rt_dequant's), not as an 8-lane vector per ray, which kept every ray and node
/// field in 8 VGPRs. The stack holds one 5-byte entry per wide node with children still to
/// visit (Ylitie, Karras and Laine, HPG 2017): the node and the rank bits of its hit children
/// not yet taken, at most one entry per level of the tree, so RT_MAX_DEPTH entries bound it.
/// Popping takes the lowest pending rank and tests that child's entry distance against the
/// current tmax, recomputed with the push's arithmetic (the entry distance does not depend on
/// tmax), so a lane enters exactly the nodes rt_wide_next enters, in its order, and its hits
/// and step counts are the same bit for bit.

/// The walk: the child to visit next, and per pushed wide node (with hit children still to
/// visit) its index and the ranks pending (bit r: the child at rank r of the walk's order):
/// 5 bytes an entry.
typedef struct RtGpuWalk {
  uint sp;
  uint node, count; /* the child to visit next: node or leaf start, leaf size (0: inner) */
  uint e_node[RT_MAX_DEPTH];
  uchar_t e_ranks[RT_MAX_DEPTH];
} RtGpuWalk;

/// The ray fields the walk reads, in one space: a scalar copy of what RtWideRay splats.
typedef struct RtGpuRay {
  float o_x, o_y, o_z, id_x, id_y, id_z;
  int neg_x, neg_y, neg_z, order_shift, order_back;
} RtGpuRay;

RT_FN RtGpuRay rt_gpu_ray(const RtRaySetup* r) {
  RtGpuRay g;
  g.o_x = r->o.x;
  g.o_y = r->o.y;
  g.o_z = r->o.z;
  g.id_x = r->inv_d.x;
  g.id_y = r->inv_d.y;
  g.id_z = r->inv_d.z;
  g.neg_x = r->inv_d.x < 0.0f;
  g.neg_y = r->inv_d.y < 0.0f;
  g.neg_z = r->inv_d.z < 0.0f;
  int bx = r->d.x < 0.0f, by = r->d.y < 0.0f, bz = r->d.z < 0.0f;
  g.order_back = bx;
  g.order_shift = (int)RT_ORDER_SHIFT + 3 * ((by ^ bx) + 2 * (bz ^ bx));
  return g;
}

#ifdef RT_QUANT
/// Child slot i's box in node n along `axis` (0-2), its minimum (hi 0) or maximum (hi 1):
/// rt_dequant's origin + step * q for that lane.
RT_FN float rt_gpu_plane(RT_GLOBAL const RtQuantNode* n, uint axis, uint hi, uint i) {
  RT_GLOBAL const float* o = &n->o_x;
  RT_GLOBAL const uchar_t* q = hi ? n->hi_x : n->lo_x;
  uint e = (n->exps >> (8u * axis)) & 0xFFu;
  return o[axis] + RT_AS_FLOAT((int)(e << 23)) * (float)q[axis * RT_WIDTH + i];
}
/// Whether child slot i is in use (rt_wide_boxes' lane mask).
RT_FN int rt_gpu_used(RT_GLOBAL const RtQuantNode* n, uint i) { return (n->exps >> (24u + i)) & 1u; }
#else
/// Child slot i's box in node n along `axis` (0-2), its minimum (hi 0) or maximum (hi 1).
RT_FN float rt_gpu_plane(RT_GLOBAL const RtWideNode* n, uint axis, uint hi, uint i) {
  /* rows: min_x, min_y, min_z, then max_x, max_y, max_z, RT_WIDTH floats each */
  RT_GLOBAL const float* rows = hi ? (RT_GLOBAL const float*)&n->max_x : (RT_GLOBAL const float*)&n->min_x;
  return rows[axis * RT_WIDTH + i];
}
/// Whether child slot i is in use.
RT_FN int rt_gpu_used(RT_GLOBAL const RtWideNode* n, uint i) { return n->child[i] != RT_INVALID; }
#endif

/// Entry distance of the ray into child slot i of node n (rt_wide_slabs' t0 for that lane).
RT_FN float rt_gpu_entry(const RtGpuRay* g, RT_GLOBAL const RT_WNODE* n, uint i, float tmin) {
  float t0 = tmin, a;
  a = (rt_gpu_plane(n, 0, (uint)g->neg_x, i) - g->o_x) * g->id_x;
  t0 = a > t0 ? a : t0;
  a = (rt_gpu_plane(n, 1, (uint)g->neg_y, i) - g->o_y) * g->id_y;
  t0 = a > t0 ? a : t0;
  a = (rt_gpu_plane(n, 2, (uint)g->neg_z, i) - g->o_z) * g->id_z;
  t0 = a > t0 ? a : t0;
  return t0;
}

/// Slot of the child at rank r in node n for the walk's order (any-hit: descending slots).
RT_FN uint rt_gpu_slot(const RtGpuRay* g, RT_GLOBAL const RT_WNODE* n, uint r, int ordered) {
  if (!ordered) return 7u - r;
  return (n->meta[g->order_back ? 7u - r : r] >> (uint)g->order_shift) & 7u;
}

/// The rank bits of node n's children the ray enters within [tmin, tmax] (rt_wide_slabs per
/// lane, in scalars).
RT_FN uint rt_gpu_node(const RtGpuRay* g, RT_GLOBAL const RT_WNODE* n, float tmin, float tmax, int ordered) {
#ifdef RT_PLAIN_SLAB
  const float widen = 1.0f;
#else
  const float widen = 1.0f + 2.0f * (3.0f * RT_REAL_EPS) / (1.0f - 3.0f * RT_REAL_EPS);
#endif
  uint ranks = 0;
#pragma unroll 1
  for (uint r = 0; r < RT_WIDTH; ++r) {
    uint i = rt_gpu_slot(g, n, r, ordered);
    if (!rt_gpu_used(n, i)) continue;
    float t0 = tmin, t1 = tmax, a, b;
    a = (rt_gpu_plane(n, 0, (uint)g->neg_x, i) - g->o_x) * g->id_x;
    b = (rt_gpu_plane(n, 0, (uint)!g->neg_x, i) - g->o_x) * g->id_x * widen;
    t0 = a > t0 ? a : t0;
    t1 = b < t1 ? b : t1;
    a = (rt_gpu_plane(n, 1, (uint)g->neg_y, i) - g->o_y) * g->id_y;
    b = (rt_gpu_plane(n, 1, (uint)!g->neg_y, i) - g->o_y) * g->id_y * widen;
    t0 = a > t0 ? a : t0;
    t1 = b < t1 ? b : t1;
    a = (rt_gpu_plane(n, 2, (uint)g->neg_z, i) - g->o_z) * g->id_z;
    b = (rt_gpu_plane(n, 2, (uint)!g->neg_z, i) - g->o_z) * g->id_z * widen;
    t0 = a > t0 ? a : t0;
    t1 = b < t1 ? b : t1;
    if (t0 <= t1) ranks |= 1u << r;
  }
  return ranks;
}

RT_FN void rt_gpu_begin(RtGpuWalk* k, uint root) {
  k->sp = 0;
  k->node = root;
  k->count = 0;
}

/// rt_wide_next's contract: the next leaf the ray enters before tmax into *first, *count;
/// returns 0 when the walk is done.
RT_FN int rt_gpu_next(RtGpuWalk* k, RT_GLOBAL const RT_WNODE* nodes, const RtGpuRay* g, float tmin, float tmax,
                      int ordered, uint* steps, uint* first, uint* count) {
  for (;;) {
    if (k->node == RT_INVALID) {
      /* pop: the lowest pending rank of the top entry whose entry distance is below tmax */
      while (k->sp > 0 && k->node == RT_INVALID) {
        uint top = k->sp - 1, ranks = k->e_ranks[top];
        uint r = rt_ctz(ranks);
        ranks &= ranks - 1u;
        uint parent = k->e_node[top];
        k->e_ranks[top] = (uchar_t)ranks;
        if (ranks == 0) k->sp--;
        RT_GLOBAL const RT_WNODE* n = nodes + parent;
        uint i = rt_gpu_slot(g, n, r, ordered);
        if (rt_gpu_entry(g, n, i, tmin) < tmax) {
          k->node = n->child[i];
          k->count = n->meta[i] & RT_LEAF_MASK;
        }
      }
      if (k->node == RT_INVALID) return 0;
    }
    if (k->count > 0) {
      *first = k->node;
      *count = k->count;
      k->node = RT_INVALID;
      return 1;
    }
    RT_GLOBAL const RT_WNODE* n = nodes + k->node;
    (*steps)++;
    uint ranks = rt_gpu_node(g, n, tmin, tmax, ordered);
    if (ranks == 0) {
      k->node = RT_INVALID;
      continue;
    }
    uint r = rt_ctz(ranks);
    ranks &= ranks - 1u;
    if (ranks != 0) {
      k->e_node[k->sp] = k->node;
      k->e_ranks[k->sp] = (uchar_t)ranks;
      k->sp++;
    }
    uint i = rt_gpu_slot(g, n, r, ordered);
    k->node = n->child[i];
    k->count = n->meta[i] & RT_LEAF_MASK;
  }
}
