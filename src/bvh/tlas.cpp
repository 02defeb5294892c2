#include "tlas.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <numeric>


#include "core/error.h"
#include "core/timer.h"
#include "morton.h"
#include "rt_simd.h"

namespace clrt {

namespace {

/// A node of the clustering before relabelling: a leaf (left < 0) holds primitive prim.
struct TmpNode {
  Aabb box;
  int32_t left = -1, right = -1;
  uint32_t prim = 0;
};

/// Clusters in structure-of-arrays form, so that distances are computed four at a time. The
/// arrays run `pad` entries past the clusters with boxes from -inf to +inf, whose unions
/// with anything have infinite area and so are never nearest.
struct Clusters {
  std::vector<float> lx, ly, lz, hx, hy, hz;
  std::vector<int32_t> node;  ///< index into the temporary tree
  size_t size = 0, pad = 0;
  Clusters(size_t capacity, size_t pad_) : pad(pad_) {
    for (auto* v : {&lx, &ly, &lz}) v->assign(capacity + pad, -INFINITY);
    for (auto* v : {&hx, &hy, &hz}) v->assign(capacity + pad, INFINITY);
    node.assign(capacity, -1);
  }
  void clear() { size = 0; }
  void push(const Aabb& b, int32_t n) {
    lx[size] = b.min.x, ly[size] = b.min.y, lz[size] = b.min.z;
    hx[size] = b.max.x, hy[size] = b.max.y, hz[size] = b.max.z;
    node[size++] = n;
  }
  /// Restores the padding after the last cluster.
  void seal() {
    for (size_t k = size; k < size + pad; ++k) {
      lx[k] = ly[k] = lz[k] = -INFINITY;
      hx[k] = hy[k] = hz[k] = INFINITY;
    }
  }
  Aabb box(size_t i) const {
    Aabb b;
    b.min = {lx[i], ly[i], lz[i]};
    b.max = {hx[i], hy[i], hz[i]};
    return b;
  }
};

/// Distances (areas of unions) from cluster i to clusters j0 = i + 1 .. i + count, offered to
/// those clusters (best, nearest) and returned as i's best among them (index -1 if none is
/// finite). Candidates reach every cluster in increasing index order, so strict < keeps the
/// lowest index among equals.
std::pair<float, int32_t> ploc_row(const Clusters& c, int32_t i, int32_t count, float* best,
                                   int32_t* nearest) {
  const int32_t j0 = i + 1;
  float row_best = INFINITY;
  int32_t row_index = -1;
  const rt_float4 lx = rt_splat4(c.lx[size_t(i)]), ly = rt_splat4(c.ly[size_t(i)]), lz = rt_splat4(c.lz[size_t(i)]);
  const rt_float4 hx = rt_splat4(c.hx[size_t(i)]), hy = rt_splat4(c.hy[size_t(i)]), hz = rt_splat4(c.hz[size_t(i)]);
  const rt_float4 inf = rt_splat4(INFINITY);
  const rt_int4 lane = rt_iset4(0, 1, 2, 3), me = rt_isplat4(i), limit = rt_isplat4(j0 + count);
  // max(h, x) and min(l, x) as SSE's maxps/minps: h > x ? h : x, l < x ? l : x.
  auto extent = [](rt_float4 h, rt_float4 l, const float* hj, const float* lj) {
    rt_float4 x = rt_load4(hj), y = rt_load4(lj);
    return RT_SELECT4(x, h, h > x) - RT_SELECT4(y, l, l < y);
  };
  rt_float4 rb = inf;
  rt_int4 ri = rt_isplat4(-1);
  for (int32_t k = 0; k < count; k += 4) {
    const size_t j = size_t(j0 + k);
    rt_float4 ex = extent(hx, lx, &c.hx[j], &c.lx[j]), ey = extent(hy, ly, &c.hy[j], &c.ly[j]);
    rt_float4 ez = extent(hz, lz, &c.hz[j], &c.lz[j]);
    rt_float4 d = (ex * ey + ey * ez) + ez * ex;
    rt_int4 idx = lane + rt_isplat4(j0 + k);
    if (k + 4 > count) d = RT_SELECT4(inf, d, idx < limit);
    rt_float4 bj = rt_load4(best + j);
    rt_int4 nj = rt_load4i(nearest + j), closer = d < bj;
    rt_float4 nb = RT_SELECT4(bj, d, closer);
    rt_int4 nn = RT_SELECT4(nj, me, closer);
    RT_STORE4(nb, best + j);
    RT_STORE4(nn, nearest + j);
    rt_int4 better = d < rb;
    rb = RT_SELECT4(rb, d, better);
    ri = RT_SELECT4(ri, idx, better);
  }
  float lane_best[4];
  int32_t lane_index[4];
  RT_STORE4(rb, lane_best);
  RT_STORE4(ri, lane_index);
  // A lane that never improved holds (inf, -1), which neither test below accepts.
  for (int l = 0; l < 4; ++l)
    if (lane_best[l] < row_best || (lane_best[l] == row_best && lane_index[l] < row_index))
      row_best = lane_best[l], row_index = lane_index[l];
  return {row_best, row_index};
}

/// One step outward from f, as std::nextafter(f, -inf) and std::nextafter(f, +inf).
float step_down(float f) {
  if (!(f > -INFINITY)) return f;  // -inf, NaN
  if (f == 0) return -std::numeric_limits<float>::denorm_min();
  uint32_t u;
  std::memcpy(&u, &f, 4);
  u = f > 0 ? u - 1 : u + 1;
  std::memcpy(&f, &u, 4);
  return f;
}
float step_up(float f) { return -step_down(-f); }

}  // namespace

BuiltTree build_ploc(const std::vector<Aabb>& boxes, int radius) {
  BuiltTree out;
  const int32_t r = std::max(1, radius);
  const std::vector<uint64_t> sorted = morton_sorted(boxes);
  if (sorted.empty()) return out;
  const size_t n = sorted.size();
  std::vector<TmpNode> tmp;
  tmp.reserve(n * 2);
  const size_t pad = size_t(r) + 4;
  Clusters cur(n, pad), next(n, pad);
  for (uint64_t key : sorted) {
    const uint32_t prim = uint32_t(key);
    TmpNode t;
    t.box = boxes[prim];
    t.prim = prim;
    cur.push(t.box, int32_t(tmp.size()));
    tmp.push_back(t);
  }
  cur.seal();
  std::vector<int32_t> nearest(n + pad);
  std::vector<float> best(n + pad);
  while (cur.size > 1) {
    const int32_t m = int32_t(cur.size);
    std::fill(best.begin(), best.begin() + m + r + 4, INFINITY);
    std::fill(nearest.begin(), nearest.begin() + m + r + 4, -1);
    for (int32_t i = 0; i < m; ++i) {
      // Distances from i to the clusters after it; those before it offered theirs already.
      auto [d, j] = ploc_row(cur, i, std::min(r, m - 1 - i), best.data(), nearest.data());
      if (d < best[size_t(i)]) best[size_t(i)] = d, nearest[size_t(i)] = j;
      // Unions too large for a float area: pair with a neighbour anyway.
      if (nearest[size_t(i)] < 0) nearest[size_t(i)] = i + 1 < m ? i + 1 : i - 1;
    }
    next.clear();
    for (int32_t i = 0; i < m; ++i) {
      int32_t j = nearest[size_t(i)];
      bool mutual = nearest[size_t(j)] == i;
      if (mutual && j < i) continue;  // merged when its partner came by
      if (mutual) {
        TmpNode t;
        t.box = cur.box(size_t(i));
        t.box.grow(cur.box(size_t(j)));
        t.left = cur.node[size_t(i)];
        t.right = cur.node[size_t(j)];
        next.push(t.box, int32_t(tmp.size()));
        tmp.push_back(t);
      } else {
        next.push(cur.box(size_t(i)), cur.node[size_t(i)]);
      }
    }
    if (next.size == cur.size) {
      // Exact ties can leave no mutual pair; merge the first two so the loop always shrinks.
      TmpNode t;
      t.box = next.box(0);
      t.box.grow(next.box(1));
      t.left = next.node[0];
      t.right = next.node[1];
      Aabb first = t.box;
      int32_t first_node = int32_t(tmp.size());
      tmp.push_back(t);
      cur.clear();
      cur.push(first, first_node);
      for (size_t k = 2; k < next.size; ++k) cur.push(next.box(k), next.node[k]);
    } else {
      std::swap(cur, next);
    }
    cur.seal();
  }
  // Breadth-first relabelling into the flat layout: children of each inner node in a pair.
  out.nodes.reserve(tmp.size());
  out.order.reserve(n);
  std::vector<int32_t> queue;
  queue.reserve(tmp.size());
  queue.push_back(cur.node[0]);
  out.nodes.push_back(RtNode{});
  for (size_t k = 0; k < queue.size(); ++k) {
    const TmpNode& t = tmp[size_t(queue[k])];
    RtNode& node = out.nodes[k];
    set_node_box(node, t.box);
    if (t.left < 0) {
      node.left_first = uint32_t(out.order.size());
      node.count = 1;
      out.order.push_back(t.prim);
    } else {
      node.left_first = uint32_t(out.nodes.size());
      node.count = 0;
      queue.push_back(t.left);
      queue.push_back(t.right);
      out.nodes.push_back(RtNode{});
      out.nodes.push_back(RtNode{});
    }
  }
  return out;
}

Tlas build_tlas(const std::vector<Aabb>& boxes, TlasBuilder builder) {
  Timer timer;
  BuiltTree tree;
  bool deep = false;
  if (builder == TlasBuilder::ploc) {
    tree = build_ploc(boxes);
    deep = tree_stats(tree.nodes).depth > RT_MAX_DEPTH;
  }
  if (builder != TlasBuilder::ploc || deep) {
    // The binned builder is depth-limited; clustering is not, so it falls back here.
    // One instance a leaf: each gets its own lane of a wide node, so its box is tested before
    // its object-space ray is made. The SAH's unit leaf cost prices an instance entry (the ray
    // moved and set up, the BLAS root tested) like one node test and kept pairs; single leaves
    // traced the armadillos' diffuse rays 8.5% faster on the host (wide), 7.5% on PoCL, the
    // swarm's 2.5%, with the same hits (session 13, docs/performance.md).
    BuildOptions options;
    options.max_leaf = 1;
    tree = build_binned_sah(boxes, options);
  }
  Tlas tlas;
  tlas.nodes = std::move(tree.nodes);
  tlas.order = std::move(tree.order);
  tlas.build_ms = timer.ms();
  return tlas;
}

BuildStats tlas_stats(const Tlas& tlas) {
  BuildStats s = tree_stats(tlas.nodes);
  s.build_ms = tlas.build_ms;
  return s;
}

namespace {

/// Output axis i of a box [lo, hi] moved by m, before rounding: the smallest and largest of
/// the corner sums. Mat4::point sums ((m0 x + m1 y) + m2 z) + m3; the same order over the
/// extreme terms.
void extreme_sums(const Mat4& m, int i, const double lo[3], const double hi[3], double& s_lo, double& s_hi) {
  for (int j = 0; j < 3; ++j) {
    double p = m(i, j) * lo[j], q = m(i, j) * hi[j];
    double t_lo = std::min(p, q), t_hi = std::max(p, q);
    s_lo = j == 0 ? t_lo : s_lo + t_lo;
    s_hi = j == 0 ? t_hi : s_hi + t_hi;
  }
}

/// The world box of per-axis extreme sums: the translation added, rounded to float and stepped
/// outward once.
Aabb box_of_sums(const Mat4& m, const double s_lo[3], const double s_hi[3]) {
  Aabb r;
  r.min = {step_down(float(s_lo[0] + m(0, 3))), step_down(float(s_lo[1] + m(1, 3))), step_down(float(s_lo[2] + m(2, 3)))};
  r.max = {step_up(float(s_hi[0] + m(0, 3))), step_up(float(s_hi[1] + m(1, 3))), step_up(float(s_hi[2] + m(2, 3)))};
  return r;
}

}  // namespace

Aabb instance_world_box(const Mat4& m, const Aabb& b) {
  if (b.empty()) return Aabb{};
  const double lo[3] = {b.min.x, b.min.y, b.min.z}, hi[3] = {b.max.x, b.max.y, b.max.z};
  double s_lo[3], s_hi[3];
  for (int i = 0; i < 3; ++i) extreme_sums(m, i, lo, hi, s_lo[i], s_hi[i]);
  return box_of_sums(m, s_lo, s_hi);
}

Aabb instance_world_box(const Mat4& m, const RtWideNode& root) {
  // The union of instance_world_box over the used lanes: per output axis the smallest (largest)
  // of the lanes' extreme sums, then rounded and stepped once. Rounded addition, conversion to
  // float and the step are monotonic, so that is bit for bit the union of the lanes' boxes.
  // Every lane is summed (unused ones masked out after), so that the loop vectorises.
  bool used[RT_WIDTH], any = false;
  for (int l = 0; l < RT_WIDTH; ++l) any |= (used[l] = root.child[l] != RT_INVALID);
  double s_lo[3], s_hi[3];
  for (int i = 0; i < 3; ++i) {
    s_lo[i] = std::numeric_limits<double>::infinity(), s_hi[i] = -s_lo[i];
    for (int l = 0; l < RT_WIDTH; ++l) {
      const double lo[3] = {root.min_x[l], root.min_y[l], root.min_z[l]};
      const double hi[3] = {root.max_x[l], root.max_y[l], root.max_z[l]};
      double a, b;
      extreme_sums(m, i, lo, hi, a, b);
      s_lo[i] = used[l] && a < s_lo[i] ? a : s_lo[i];
      s_hi[i] = used[l] && b > s_hi[i] ? b : s_hi[i];
    }
  }
  return any ? box_of_sums(m, s_lo, s_hi) : Aabb{};
}

}  // namespace clrt
