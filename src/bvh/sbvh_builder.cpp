#include "sbvh_builder.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "core/error.h"
#include "simd4.h"

namespace clrt {

namespace {

constexpr int kObjectBins = 32, kSpatialBins = 16;
/// Nodes of fewer references than kSmallNode bin spatially into kSmallSpatialBins slabs and
/// nodes of fewer than kMinSpatial are not split spatially at all: on the 202k dragon (with
/// reinsertion after) SAH 42.77 against 42.75 with 16 slabs everywhere, for two thirds of the
/// CPU time (1.01 against 1.48 s for the process).
constexpr size_t kSmallNode = 256, kMinSpatial = 16;
/// Nodes of fewer references than this bin their centroids into kSmallObjectBins.
constexpr size_t kSmallObjectNode = 32;
constexpr int kSmallObjectBins = 8;
constexpr int kSmallSpatialBins = 8;
/// Spatial splits are tried where the object split's children overlap by more than this
/// fraction of the root's area (Stich et al.'s alpha), and nodes of at most kBinnedBelow
/// references are finished by the binned SAH builder over their references' boxes. Measured
/// on the 871k dragon before reinsertion (SBVH build ms / SAH): alpha 1e-5 1137 / 47.77, 1e-4
/// 1100 / 47.83, 1e-3 743 / 47.97, no spatial splits 436 / 48.78; binned below 256 with alpha
/// 1e-5 858 / 47.87, with 1e-4 789 / 47.88, with 1e-3 637 / 48.01; below 2048 (1e-5) 686 / 48.11.
constexpr float kOverlapAlpha = 1e-3f;
constexpr size_t kBinnedBelow = 256;
/// Subtrees of at most this many references go to one thread of the pool.
constexpr size_t kSubtreeGrain = 8192;
constexpr float kInf = std::numeric_limits<float>::infinity();

using namespace simd4;

/// A box in two four-float vectors; lane 3 is not part of the box (a reference keeps its
/// primitive index there).
struct Box {
  F4 lo = splat4(kInf), hi = splat4(-kInf);
  void grow(const Box& b) { lo = vmin(lo, b.lo), hi = vmax(hi, b.hi); }
  void grow(const Vec3& p) { grow(Box{make4(p.x, p.y, p.z, 0.0f), make4(p.x, p.y, p.z, 0.0f)}); }
  bool empty() const { return (rt_bits4(lo <= hi) & 7u) != 7u; }
  float half_area() const {
    if (empty()) return 0.0f;
    F4 e = hi - lo;
    return e[0] * e[1] + e[1] * e[2] + e[2] * e[0];
  }
  Box intersect(const Box& b) const { return Box{vmax(lo, b.lo), vmin(hi, b.hi)}; }
  F4 centroid2() const { return lo + hi; }
};

/// A triangle's part in a node: its box, with the triangle's index in lane 3 of hi.
struct Ref {
  Box box;
  uint32_t prim() const {
    uint32_t p;
    float f = box.hi[3];
    std::memcpy(&p, &f, 4);
    return p;
  }
  static Ref make(const Box& b, uint32_t prim) {
    Ref r{b};
    float f;
    std::memcpy(&f, &prim, 4);
    r.box.hi[3] = f;
    return r;
  }
};

struct Tri {
  Vec3 v[3];
};

/// A node's references and the references its subtree may grow to.
struct Task {
  std::vector<Ref> refs;
  Box box;
  size_t limit = 0;
  int depth = 1;
};

/// The next float above / below f (finite f).
float next_up(float f) {
  if (f == 0.0f) return std::numeric_limits<float>::denorm_min();
  uint32_t u;
  std::memcpy(&u, &f, 4);
  u += f > 0 ? 1 : -1;
  std::memcpy(&f, &u, 4);
  return f;
}
float next_down(float f) { return -next_up(-f); }

/// Boxes of the parts of triangle t on either side of the plane p[axis] = plane, exactly:
/// the corners on each side and the edges' crossings (computed in double, rounded outwards
/// by one more step, so each float box holds its exact part); the boxes meet at the plane.
void split_triangle(const Tri& t, int axis, float plane, Box& left, Box& right) {
  left = Box{}, right = Box{};
  for (int k = 0; k < 3; ++k) {
    const Vec3& a = t.v[k];
    const Vec3& b = t.v[(k + 1) % 3];
    if (a[axis] <= plane) left.grow(a);
    if (a[axis] >= plane) right.grow(a);
    if ((a[axis] < plane && b[axis] > plane) || (a[axis] > plane && b[axis] < plane)) {
      const double s = (double(plane) - a[axis]) / (double(b[axis]) - a[axis]);
      Box p;
      for (int q = 0; q < 3; ++q) {
        if (q == axis) {
          p.lo[q] = p.hi[q] = plane;
        } else {
          const float x = float(double(a[q]) + (double(b[q]) - a[q]) * s);
          p.lo[q] = next_down(x), p.hi[q] = next_up(x);
        }
      }
      left.grow(p);
      right.grow(p);
    }
  }
}

struct Split {
  float cost = kInf;  ///< sum of half area times references over both children
  int axis = -1;
  int bin = 0;        ///< first bin of the right child
  bool spatial = false;
  Box left, right;
  size_t left_count = 0, right_count = 0;
  float bin_lo = 0, bin_scale = 0;  ///< the object split's centroid binning on its axis
  int bins = 0;                     ///< and its bin count
  float plane = 0;                  ///< the spatial split's plane
};

class SpatialBuilder {
 public:
  SpatialBuilder(const std::vector<Tri>& tris, const BuildOptions& o, float root_area)
      : tris_(tris), max_leaf_(std::max(1, o.max_leaf)), max_depth_(std::max(1, o.max_depth)),
        overlap_min_(kOverlapAlpha * root_area) {}

  /// Splits t into l and r (references, boxes, budgets, depth; t's references are freed) or
  /// returns false where t is a leaf. Touches nothing shared, so threads may call it at once.
  bool decide(Task& t, Task& l, Task& r, SpatialStats& st) const {
    const size_t n = t.refs.size();
    Split best;
    if (n > 1 && t.depth < max_depth_) {
      best = object_split(t, centroid_box(t));
      if (t.refs.size() < t.limit && n >= kMinSpatial) {
        float overlap = best.axis >= 0 ? best.left.intersect(best.right).half_area() : kInf;
        if (overlap > overlap_min_) {
          Split s = spatial_split(t);
          if (s.cost < best.cost && s.left_count + s.right_count <= t.limit) best = s;
        }
      }
    }
    const float area = t.box.half_area();
    const float leaf_cost = kIntersectCost * float(n) * area;
    const float split_cost = kTraversalCost * area + kIntersectCost * best.cost;
    const bool leaf = n <= 1 || t.depth >= max_depth_ || (n <= size_t(max_leaf_) && split_cost >= leaf_cost);
    if (leaf) return false;
    if (best.axis < 0) best = median_split(t);
    if (best.spatial)
      partition_spatial(t, best, l, r);
    else
      partition_object(t, best, l, r);
    if (l.refs.empty() || r.refs.empty()) {
      // unsplitting sent every reference one way: fall back to the object split
      l = Task{}, r = Task{};
      if (best.spatial) {
        best = object_split(t, centroid_box(t));
        if (best.axis < 0) best = median_split(t);
        partition_object(t, best, l, r);
      }
      if (l.refs.empty() || r.refs.empty()) {
        best = median_split(t);
        l = Task{}, r = Task{};
        partition_object(t, best, l, r);
      }
    }
    (best.spatial ? st.spatial_splits : st.object_splits)++;
    // the budget left over is shared by the children's sizes
    const size_t used = l.refs.size() + r.refs.size();
    const size_t slack = t.limit > used ? t.limit - used : 0;
    l.limit = l.refs.size() + slack * l.refs.size() / used;
    r.limit = r.refs.size() + (slack - (l.limit - l.refs.size()));
    l.depth = r.depth = t.depth + 1;
    for (Task* c : {&l, &r}) {
      c->box = Box{};
      for (const Ref& q : c->refs) c->box.grow(q.box);
    }
    std::vector<Ref>().swap(t.refs);
    return true;
  }

  /// Writes a leaf of t's references into node, appending them to order.
  static void write_leaf(RtNode& node, const Task& t, std::vector<uint32_t>& order) {
    write(node, t.box, uint32_t(order.size()), uint32_t(t.refs.size()));
    for (const Ref& r : t.refs) order.push_back(r.prim());
  }

  /// Writes an inner node whose children go to the next two slots of nodes; returns the first.
  static uint32_t write_inner(BigVector<RtNode>& nodes, uint32_t index, const Box& box) {
    const uint32_t first = uint32_t(nodes.size());
    nodes.resize(nodes.size() + 2);
    write(nodes[index], box, first, 0);
    return first;
  }

 private:
  const std::vector<Tri>& tris_;
  int max_leaf_, max_depth_;
  float overlap_min_;

  static void write(RtNode& node, const Box& b, uint32_t left_first, uint32_t count) {
    node.min_x = b.lo[0], node.min_y = b.lo[1], node.min_z = b.lo[2];
    node.max_x = b.hi[0], node.max_y = b.hi[1], node.max_z = b.hi[2];
    node.left_first = left_first;
    node.count = count;
  }

  /// Sweeps bins (boxes, counts entering on the left, counts leaving on the right) for the
  /// cheapest boundary; keeps it in best when cheaper.
  static void sweep(const Box* bins, const size_t* enter, const size_t* exit, int nb, int axis, bool spatial,
                    Split& best) {
    float right_area[kObjectBins];
    size_t right_n[kObjectBins];
    Box acc;
    size_t cnt = 0;
    for (int i = nb - 1; i > 0; --i) {
      acc.grow(bins[i]);
      cnt += exit[i];
      right_area[i] = acc.half_area();
      right_n[i] = cnt;
    }
    acc = Box{};
    cnt = 0;
    int found = 0;
    size_t found_left = 0;
    for (int i = 1; i < nb; ++i) {
      acc.grow(bins[i - 1]);
      cnt += enter[i - 1];
      if (cnt == 0 || right_n[i] == 0) continue;
      const float c = acc.half_area() * float(cnt) + right_area[i] * float(right_n[i]);
      if (c < best.cost) best.cost = c, found = i, found_left = cnt;
    }
    if (found == 0) return;
    best.axis = axis, best.bin = found, best.spatial = spatial;
    best.left = Box{}, best.right = Box{};
    for (int i = 0; i < nb; ++i) (i < found ? best.left : best.right).grow(bins[i]);
    best.left_count = found_left, best.right_count = right_n[found];
  }

  static int object_bin(float c2, float lo, float scale, int nb) {
    return std::clamp(int((c2 - lo) * scale), 0, nb - 1);
  }

  static Box centroid_box(const Task& t) {
    Box c;
    for (const Ref& r : t.refs) {
      const F4 p = r.box.centroid2();
      c.lo = vmin(c.lo, p), c.hi = vmax(c.hi, p);
    }
    return c;
  }

  /// Bins the twice-centroids along the three axes in one pass over the references.
  Split object_split(const Task& t, const Box& centroids) const {
    Split best;
    const int nb = t.refs.size() < kSmallObjectNode ? kSmallObjectBins : kObjectBins;
    const F4 ext = centroids.hi - centroids.lo;
    float scale[4] = {0, 0, 0, 0};
    for (int a = 0; a < 3; ++a) scale[a] = ext[a] > 0 ? float(nb) * (1.0f - 1e-6f) / ext[a] : 0.0f;
    const F4 scale4 = load4(scale);
    // per-thread bins, cleared as far as used (a node of a few references would otherwise
    // spend more on clearing 96 boxes than on binning)
    thread_local Box bins[3][kObjectBins];
    thread_local size_t count[3][kObjectBins];
    for (int a = 0; a < 3; ++a)
      for (int b = 0; b < nb; ++b) bins[a][b] = Box{}, count[a][b] = 0;
    const rt_int4 top = rt_isplat4(nb - 1);
    for (const Ref& r : t.refs) {
      rt_int4 k = __builtin_convertvector((r.box.centroid2() - centroids.lo) * scale4, rt_int4);
      k = RT_SELECT4(k, top, k > top);
      k = RT_SELECT4(k, rt_isplat4(0), k < rt_isplat4(0));
      for (int a = 0; a < 3; ++a) {
        bins[a][k[a]].grow(r.box);
        count[a][k[a]]++;
      }
    }
    for (int a = 0; a < 3; ++a) {
      if (!(ext[a] > 0)) continue;
      sweep(bins[a], count[a], count[a], nb, a, false, best);
      if (best.axis == a) best.bin_lo = centroids.lo[a], best.bin_scale = scale[a], best.bins = nb;
    }
    return best;
  }

  /// Slab boundaries of the node box along axis a: planes[0] = lo, planes[kSpatialBins] = hi.
  static void planes_of(const Box& b, int a, int nb, float* planes) {
    const float lo = b.lo[a], ext = b.hi[a] - lo;
    for (int k = 0; k <= nb; ++k) planes[k] = lo + ext * float(k) / float(nb);
    planes[nb] = b.hi[a];
  }
  /// The slab k with planes[k] <= x < planes[k + 1] (the last one for x at the top).
  static int slab_of(float x, const float* planes, int nb, float inv) {
    int k = std::clamp(int((x - planes[0]) * inv), 0, nb - 1);
    while (k > 0 && x < planes[k]) --k;
    while (k < nb - 1 && x >= planes[k + 1]) ++k;
    return k;
  }

  Split spatial_split(const Task& t) const {
    Split best;
    const int nb = t.refs.size() < kSmallNode ? kSmallSpatialBins : kSpatialBins;
    for (int a = 0; a < 3; ++a) {
      if (!(t.box.hi[a] > t.box.lo[a])) continue;
      float planes[kSpatialBins + 1];
      planes_of(t.box, a, nb, planes);
      const float inv = float(nb) / (t.box.hi[a] - t.box.lo[a]);
      Box bins[kSpatialBins];
      size_t enter[kSpatialBins] = {}, exit[kSpatialBins] = {};
      for (const Ref& r : t.refs) {
        const int b0 = slab_of(r.box.lo[a], planes, nb, inv), b1 = slab_of(r.box.hi[a], planes, nb, inv);
        enter[b0]++;
        exit[b1]++;
        if (b0 == b1) {
          bins[b0].grow(r.box);
          continue;
        }
        // the part in slab b is what lies left of plane b + 1 within what was right of plane b
        Box rest = r.box;
        for (int b = b0; b < b1; ++b) {
          Box l, rr;
          split_triangle(tris_[r.prim()], a, planes[b + 1], l, rr);
          const Box part = l.intersect(rest);
          if (!part.empty()) bins[b].grow(part);
          rest = rr.intersect(rest);
        }
        if (!rest.empty()) bins[b1].grow(rest);
      }
      sweep(bins, enter, exit, nb, a, true, best);
      if (best.axis == a && best.spatial) best.plane = planes[best.bin];
    }
    return best;
  }

  /// Halves by index order: for coincident centroids (no split separates them).
  static Split median_split(const Task& t) {
    Split s;
    s.axis = 3;
    s.bin = int(t.refs.size() / 2);
    return s;
  }

  void partition_object(Task& t, const Split& s, Task& l, Task& r) const {
    if (s.axis == 3) {
      l.refs.assign(t.refs.begin(), t.refs.begin() + s.bin);
      r.refs.assign(t.refs.begin() + s.bin, t.refs.end());
      return;
    }
    l.refs.reserve(s.left_count);
    r.refs.reserve(s.right_count);
    for (const Ref& q : t.refs)
      (object_bin(q.box.centroid2()[s.axis], s.bin_lo, s.bin_scale, s.bins) < s.bin ? l : r).refs.push_back(q);
  }

  void partition_spatial(Task& t, const Split& s, Task& l, Task& r) const {
    const int a = s.axis;
    const float plane = s.plane;
    Box lb = s.left, rb = s.right;
    size_t nl = s.left_count, nr = s.right_count;
    l.refs.reserve(nl);
    r.refs.reserve(nr);
    for (const Ref& q : t.refs) {
      if (q.box.hi[a] <= plane) {
        l.refs.push_back(q);
        continue;
      }
      if (q.box.lo[a] >= plane) {
        r.refs.push_back(q);
        continue;
      }
      // Stich's unsplitting: keep the reference whole on one side where that costs less
      Box lu = lb, ru = rb;
      lu.grow(q.box);
      ru.grow(q.box);
      const float c_split = lb.half_area() * float(nl) + rb.half_area() * float(nr);
      const float c_left = lu.half_area() * float(nl) + rb.half_area() * float(nr - 1);
      const float c_right = lb.half_area() * float(nl - 1) + ru.half_area() * float(nr);
      if (c_left < c_split && c_left <= c_right) {
        l.refs.push_back(q);
        lb = lu, nr--;
        continue;
      }
      if (c_right < c_split) {
        r.refs.push_back(q);
        rb = ru, nl--;
        continue;
      }
      Box left, right;
      split_triangle(tris_[q.prim()], a, plane, left, right);
      left = left.intersect(q.box), right = right.intersect(q.box);
      if (!left.empty()) l.refs.push_back(Ref::make(left, q.prim()));
      if (!right.empty()) r.refs.push_back(Ref::make(right, q.prim()));
      if (left.empty() && right.empty()) l.refs.push_back(q);
    }
  }
};

/// Builds t's subtree with the binned SAH builder over its references' boxes into nodes[index]
/// and appended nodes, its leaves' references appended to order. False, with nothing
/// written, where the binned builder would leave a reference out (a box it does not take).
bool finish_binned(const Task& t, uint32_t index, const BuildOptions& options, BigVector<RtNode>& nodes,
                   std::vector<uint32_t>& order) {
  std::vector<Aabb> boxes(t.refs.size());
  for (size_t i = 0; i < t.refs.size(); ++i) {
    const Box& b = t.refs[i].box;
    boxes[i].min = {b.lo[0], b.lo[1], b.lo[2]};
    boxes[i].max = {b.hi[0], b.hi[1], b.hi[2]};
  }
  BuildOptions o = options;
  o.threads = 1;
  o.max_depth = options.max_depth - t.depth + 1;
  BuiltTree sub = build_binned_sah(boxes, o);
  if (sub.order.size() != t.refs.size()) return false;
  const uint32_t node_base = uint32_t(nodes.size()) - 1, order_base = uint32_t(order.size());
  for (RtNode& n : sub.nodes) n.left_first += n.count > 0 ? order_base : node_base;
  nodes[index] = sub.nodes[0];
  nodes.insert(nodes.end(), sub.nodes.begin() + 1, sub.nodes.end());
  for (uint32_t k : sub.order) order.push_back(t.refs[k].prim());
  return true;
}

}  // namespace

BuiltTree build_spatial_sah(size_t count, const std::function<bool(size_t, Vec3*)>& triangle_of,
                            const BuildOptions& options, SpatialStats* stats_out) {
  BuiltTree tree;
  if (count >= size_t(RT_INVALID) / 4) throw Error("BVH build", "too many primitives");
  std::vector<Tri> tris(count);
  Task root;
  root.refs.reserve(count);
  for (size_t i = 0; i < count; ++i) {
    if (!triangle_of(i, tris[i].v)) continue;
    Box b;
    for (const Vec3& p : tris[i].v) b.grow(p);
    bool finite_box = true;
    for (int a = 0; a < 3; ++a) finite_box = finite_box && std::isfinite(b.lo[a]) && std::isfinite(b.hi[a]);
    if (!finite_box || b.empty()) continue;
    root.refs.push_back(Ref::make(b, uint32_t(i)));
    root.box.grow(b);
  }
  SpatialStats stats;
  stats.triangles = root.refs.size();
  if (root.refs.empty()) {
    if (stats_out) *stats_out = stats;
    return tree;
  }
  root.limit = size_t(double(root.refs.size()) * std::max(1.0, options.max_references));
  const float root_area = root.box.half_area();
  SpatialBuilder builder(tris, options, root_area);

  // The top of the tree on this thread, breadth-first, down to subtrees of kSubtreeGrain
  // references (fewer for small builds), which the pool then builds into their own arrays.
  tree.nodes.resize(1);
  struct Pending {
    Task task;
    uint32_t index;
  };
  std::vector<Pending> level, subtrees;
  level.push_back({std::move(root), 0});
  const size_t grain = std::max<size_t>(kSubtreeGrain, stats.triangles / 64);
  while (!level.empty()) {
    // this level's nodes split at once on the pool, then laid out in order
    std::vector<Pending> open;
    for (Pending& p : level) (p.task.refs.size() <= grain ? subtrees : open).push_back(std::move(p));
    std::vector<Task> left(open.size()), right(open.size());
    std::vector<SpatialStats> st(open.size());
    std::vector<char> inner(open.size());
    parallel_tasks(open.size(), options.threads, stats.triangles,
                   [&](size_t j) { inner[j] = builder.decide(open[j].task, left[j], right[j], st[j]); });
    level.clear();
    for (size_t j = 0; j < open.size(); ++j) {
      stats.spatial_splits += st[j].spatial_splits, stats.object_splits += st[j].object_splits;
      if (!inner[j]) {
        SpatialBuilder::write_leaf(tree.nodes[open[j].index], open[j].task, tree.order);
        continue;
      }
      const uint32_t first = SpatialBuilder::write_inner(tree.nodes, open[j].index, open[j].task.box);
      level.push_back({std::move(left[j]), first});
      level.push_back({std::move(right[j]), first + 1});
    }
  }
  struct Part {
    BigVector<RtNode> nodes;
    std::vector<uint32_t> order;
    SpatialStats stats;
  };
  std::vector<Part> parts(subtrees.size());
  parallel_tasks(subtrees.size(), options.threads, stats.triangles, [&](size_t j) {
    SpatialBuilder local(tris, options, root_area);
    Part& part = parts[j];
    part.nodes.resize(1);
    std::vector<std::pair<Task, uint32_t>> stack;
    stack.emplace_back(std::move(subtrees[j].task), 0);
    while (!stack.empty()) {
      auto [task, index] = std::move(stack.back());
      stack.pop_back();
      if (task.refs.size() <= kBinnedBelow && task.depth < options.max_depth &&
          finish_binned(task, index, options, part.nodes, part.order))
        continue;
      Task l, r;
      if (!local.decide(task, l, r, part.stats)) {
        SpatialBuilder::write_leaf(part.nodes[index], task, part.order);
        continue;
      }
      const uint32_t first = SpatialBuilder::write_inner(part.nodes, index, task.box);
      stack.emplace_back(std::move(r), first + 1);
      stack.emplace_back(std::move(l), first);  // the left child first
    }
  });
  // Each subtree's root replaces its placeholder; its other nodes and leaves are appended.
  for (size_t j = 0; j < parts.size(); ++j) {
    Part& part = parts[j];
    const uint32_t node_base = uint32_t(tree.nodes.size()) - 1, order_base = uint32_t(tree.order.size());
    for (RtNode& n : part.nodes) n.left_first += n.count > 0 ? order_base : node_base;
    tree.nodes[subtrees[j].index] = part.nodes[0];
    tree.nodes.insert(tree.nodes.end(), part.nodes.begin() + 1, part.nodes.end());
    tree.order.insert(tree.order.end(), part.order.begin(), part.order.end());
    stats.spatial_splits += part.stats.spatial_splits;
    stats.object_splits += part.stats.object_splits;
  }
  stats.references = tree.order.size();
  if (stats_out) *stats_out = stats;
  return tree;
}

}  // namespace clrt
