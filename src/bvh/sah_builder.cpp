#include "sah_builder.h"

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <memory>
#include <new>

#if defined(__linux__)
#include <sys/mman.h>
#endif

#include "core/error.h"
#include "core/thread_pool.h"
#include "simd4.h"

namespace clrt {

void advise_huge_pages(const void* p, size_t bytes) {
#if defined(__linux__) && defined(MADV_HUGEPAGE)
  constexpr uintptr_t kHuge = uintptr_t(2) << 20;
  uintptr_t begin = (uintptr_t(p) + kHuge - 1) & ~(kHuge - 1);
  uintptr_t end = (uintptr_t(p) + bytes) & ~(kHuge - 1);
  if (end > begin) madvise(reinterpret_cast<void*>(begin), end - begin, MADV_HUGEPAGE);
#else
  (void)p;
  (void)bytes;
#endif
}

namespace {

using namespace simd4;

/// A primitive as the builder moves it: box and index in 32 bytes (Embree's PrimRef). The
/// fourth float of hi stays 0 so that centroid arithmetic never meets the id's bits.
struct alignas(32) PrimRef {
  float lo[3];
  uint32_t id;
  float hi[3];
  float zero;
};

/// Box in two F4s; the fourth lanes are ignored.
struct Box4 {
  F4 lo, hi;
  static Box4 empty() { return {splat4(INFINITY), splat4(-INFINITY)}; }
  void grow(F4 l, F4 h) { lo = vmin(lo, l), hi = vmax(hi, h); }
  void grow(const Box4& b) { grow(b.lo, b.hi); }
  void grow(const PrimRef& p) { grow(load4(p.lo), load4(p.hi)); }
  F4 extent() const { return hi - lo; }
  float half_area() const {
    float d[4];
    store4(d, hi - lo);
    return d[0] * d[1] + d[1] * d[2] + d[2] * d[0];
  }
};

/// Twice the centroid (lo + hi), with a zero fourth lane; the builder works in these units.
inline F4 centroid2(const PrimRef& p) { return xyz0(load4(p.lo)) + load4(p.hi); }

/// What a task knows of its primitives: the union of their boxes and of their centroids.
struct Bounds {
  Box4 box = Box4::empty();   ///< primitive boxes
  Box4 cbox = Box4::empty();  ///< centroids (centroid2 units)
  void grow(F4 l, F4 h) {
    box.grow(l, h);
    F4 c = xyz0(l) + h;
    cbox.grow(c, c);
  }
  void grow(const PrimRef& p) { grow(load4(p.lo), load4(p.hi)); }
  void grow(const Bounds& b) { box.grow(b.box), cbox.grow(b.cbox); }
};

constexpr int kMaxBins = 64;
/// Nodes of at most this many primitives try every partition (2^(n-1) - 1 of them).
constexpr uint32_t kExactMax = 3;
/// Nodes of at most this many primitives use the exact sweep instead of bins (the sorting
/// networks in SubtreeBuilder::sweep handle up to 8).
constexpr uint32_t kSweepMax = 8;
/// Nodes of fewer primitives than kSmallNode are binned with at most kSmallBins bins: half
/// the cost of the SAH sweep over the bins, for a tree within 0.02% of the SAH cost.
constexpr uint32_t kSmallNode = 32;
constexpr int kSmallBins = 8;
/// Subtrees of at most this many primitives are built by one thread; the top of the tree
/// above them is built level by level with every node's work spread over the threads.
constexpr uint32_t kSubtreeGrain = 16384, kSubtreeGrainMin = 2048;
/// Top-level nodes are binned and partitioned in chunks of about this many primitives.
constexpr uint32_t kChunk = 32768;
/// Below this many primitives the build runs on the calling thread alone.
constexpr size_t kParallelMin = 8192;
/// Passes over all primitives (and top levels) use the threads from this many primitives.
constexpr size_t kBulkMin = 65536;

/// Maps twice-centroids to bins: bin = clamp(int((c - cmin) * scale), 0, bins - 1).
struct Binner {
  F4 cmin, scale, top;
  float cmin_s[4], scale_s[4];
  int bins;
  Binner(const Box4& cbox, int nb) : bins(nb) {
    float lo[4], hi[4], s[4];
    store4(lo, cbox.lo);
    store4(hi, cbox.hi);
    for (int a = 0; a < 3; ++a) {
      float ext = hi[a] - lo[a];
      s[a] = ext > 0 ? float(nb) / ext : 0.0f;
      if (!std::isfinite(s[a])) s[a] = 0.0f;
    }
    cmin = make4(lo[0], lo[1], lo[2], 0.0f);
    scale = make4(s[0], s[1], s[2], 0.0f);
    top = splat4(float(nb - 1));
    store4(cmin_s, cmin);
    store4(scale_s, scale);
  }
  /// Byte offsets (bin_offsets4) of p's bin along each axis (lanes 0-2).
  void bin(const PrimRef& p, uint32_t* offsets) const {
    bin_offsets4(vmin(vmax((centroid2(p) - cmin) * scale, splat4(0.0f)), top), offsets);
  }
  /// Same test as bin(p)[axis] < split, in scalar arithmetic (split is at least 1).
  bool left_of(const PrimRef& p, int axis, int split) const {
    float f = (p.lo[axis] + p.hi[axis] - cmin_s[axis]) * scale_s[axis];
    return !(f >= float(split));
  }
};

/// Bins of the three axes, bin-major so that one step of the SAH sweep reads all three. The
/// unused fourth column makes a box entry sit at 8 times the byte offset of its count.
struct BinSet {
  Box4 box[kMaxBins][4];
  uint32_t count[kMaxBins][4];  ///< per axis; the fourth stays 0
  void clear(int nb) {
    for (int k = 0; k < nb; ++k) {
      for (int a = 0; a < 3; ++a) box[k][a] = Box4::empty();
      for (int a = 0; a < 4; ++a) count[k][a] = 0;
    }
  }
  void merge(const BinSet& o, int nb) {
    for (int k = 0; k < nb; ++k)
      for (int a = 0; a < 3; ++a) box[k][a].grow(o.box[k][a]), count[k][a] += o.count[k][a];
  }
  void add_at(uint32_t offset, F4 lo, F4 hi) {
    reinterpret_cast<Box4*>(reinterpret_cast<char*>(box) + size_t(offset) * 8)->grow(lo, hi);
    ++*reinterpret_cast<uint32_t*>(reinterpret_cast<char*>(count) + offset);
  }
  /// Bins prims [begin, end) along all three axes in one pass (Wald 2007), two at a time so
  /// that consecutive updates of one bin overlap less.
  void add(const PrimRef* prims, uint32_t begin, uint32_t end, const Binner& bn) {
    uint32_t i = begin;
    for (; i + 2 <= end; i += 2) {
      const PrimRef &p0 = prims[i], &p1 = prims[i + 1];
      uint32_t o0[4], o1[4];
      bn.bin(p0, o0);
      bn.bin(p1, o1);
      F4 l0 = load4(p0.lo), h0 = load4(p0.hi), l1 = load4(p1.lo), h1 = load4(p1.hi);
      for (int a = 0; a < 3; ++a) add_at(o0[a], l0, h0), add_at(o1[a], l1, h1);
    }
    if (i < end) {
      uint32_t o[4];
      bn.bin(prims[i], o);
      for (int a = 0; a < 3; ++a) add_at(o[a], load4(prims[i].lo), load4(prims[i].hi));
    }
  }
};

/// The cheapest split found: axis (-1 if none), the bin or sorted position where the right
/// child starts, and its SAH cost area(left) * n(left) + area(right) * n(right).
struct Split {
  int axis = -1, pos = 0;
  float cost = INFINITY;
};

/// Running best of the three axes' sweeps, one axis per lane; ties keep the earlier
/// position, and pick() prefers the lower axis, so the choice is that of a scalar scan.
struct BestSplit3 {
  F4 cost = splat4(INFINITY), pos = splat4(0.0f);
  void offer(F4 c, float at) {
    M4 better = less4(c, cost);
    cost = select4(better, c, cost);
    pos = select4(better, splat4(at), pos);
  }
  Split pick() const {
    float c[4], p[4];
    store4(c, cost);
    store4(p, pos);
    Split best;
    for (int a = 0; a < 3; ++a)
      if (c[a] < best.cost) best = {a, int(p[a]), c[a]};
    return best;
  }
};

/// Binned SAH: sweeps the bins from the right storing areas and counts, then from the left
/// evaluating every bin boundary, all three axes at once.
Split best_binned_split(const BinSet& bins, int nb) {
  F4 right_area[kMaxBins], right_count[kMaxBins];
  Box4 a0 = Box4::empty(), a1 = a0, a2 = a0;
  for (int k = nb - 1; k > 0; --k) {
    a0.grow(bins.box[k][0]), a1.grow(bins.box[k][1]), a2.grow(bins.box[k][2]);
    right_area[k] = half_areas3(a0.extent(), a1.extent(), a2.extent());
    right_count[k] = (k + 1 < nb ? right_count[k + 1] : splat4(0.0f)) + counts4(bins.count[k]);
  }
  a0 = a1 = a2 = Box4::empty();
  F4 left_count = splat4(0.0f);
  const F4 zero = splat4(0.0f);
  BestSplit3 best;
  for (int k = 0; k < nb - 1; ++k) {
    a0.grow(bins.box[k][0]), a1.grow(bins.box[k][1]), a2.grow(bins.box[k][2]);
    left_count = left_count + counts4(bins.count[k]);
    F4 cost = half_areas3(a0.extent(), a1.extent(), a2.extent()) * left_count +
              right_area[k + 1] * right_count[k + 1];
    // Both sides must hold primitives (an empty side's area is not finite anyway).
    M4 both = less4(zero, left_count) & less4(zero, right_count[k + 1]);
    best.offer(select4(both, cost, splat4(INFINITY)), float(k + 1));
  }
  return best.pick();
}

/// In-place partition of [begin, end) by bn.left_of; returns the first right primitive and
/// accumulates both sides' bounds. Blocks of 64 from each end are classified without
/// branches, recording the offsets of misplaced primitives, which are then swapped in pairs
/// (Edelkamp & Weiss, "BlockQuicksort", 2016): a Hoare partition mispredicts about once
/// per primitive. What is left in the middle takes the plain two-sided loop.
uint32_t partition(PrimRef* prims, uint32_t begin, uint32_t end, const Binner& bn, int axis, int split,
                   Bounds& left, Bounds& right) {
  constexpr int kBlock = 64;
  uint8_t off_l[kBlock], off_r[kBlock];
  int nl = 0, nr = 0, sl = 0, sr = 0;  // pending offsets in each block, and the first one
  PrimRef* l = prims + begin;
  PrimRef* r = prims + end;  // [l, r) is not yet known to be in place
  while (r - l > 2 * kBlock) {
    if (nl == 0) {
      sl = 0;
      for (int i = 0; i < kBlock; ++i) off_l[nl] = uint8_t(i), nl += !bn.left_of(l[i], axis, split);
    }
    if (nr == 0) {
      sr = 0;
      for (int i = 0; i < kBlock; ++i) off_r[nr] = uint8_t(i), nr += bn.left_of(r[-1 - i], axis, split);
    }
    const int m = std::min(nl, nr);
    for (int k = 0; k < m; ++k) std::swap(l[off_l[sl + k]], r[-1 - off_r[sr + k]]);
    nl -= m, nr -= m, sl += m, sr += m;
    if (nl == 0) l += kBlock;
    if (nr == 0) r -= kBlock;
  }
  for (;;) {
    while (l < r && bn.left_of(*l, axis, split)) ++l;
    while (l < r && !bn.left_of(*(r - 1), axis, split)) --r;
    if (l >= r) break;
    std::swap(*l++, *--r);
  }
  const uint32_t mid = uint32_t(l - prims);
  for (uint32_t i = begin; i < mid; ++i) left.grow(prims[i]);
  for (uint32_t i = mid; i < end; ++i) right.grow(prims[i]);
  return mid;
}

/// A node to build: its slot, primitive range, depth (root 1) and bounds.
struct Task {
  Bounds bounds;
  uint32_t node, begin, end;
  int depth;
};

/// Build parameters after clamping.
struct Params {
  int bins, max_leaf, max_depth, min_leaf;
};

void write_node(RtNode& n, const Box4& b, uint32_t left_first, uint32_t count) {
  float lo[4], hi[4];
  store4(lo, b.lo);
  store4(hi, b.hi);
  n.min_x = lo[0], n.min_y = lo[1], n.min_z = lo[2];
  n.max_x = hi[0], n.max_y = hi[1], n.max_z = hi[2];
  n.left_first = left_first;
  n.count = count;
}

/// SAH leaf test: keep a leaf when splitting costs no less and the leaf is small enough.
bool prefer_leaf(const Task& t, const Split& s, const Params& p) {
  uint32_t count = t.end - t.begin;
  float area = t.bounds.box.half_area();
  float leaf_cost = kIntersectCost * float(count) * area;
  float split_cost = kTraversalCost * area + kIntersectCost * s.cost;
  return split_cost >= leaf_cost && count <= uint32_t(p.max_leaf);
}

/// Grows b by the primitives [begin, end).
void bounds_of(const PrimRef* prims, uint32_t begin, uint32_t end, Bounds& b) {
  for (uint32_t i = begin; i < end; ++i) b.grow(prims[i]);
}

/// Builds one subtree depth-first on the calling thread, into a region of the final node
/// array or of a scratch array (then index_base is 0 and the caller offsets the inner
/// nodes' left_first when copying); leaves refer to primitive slots.
class SubtreeBuilder {
 public:
  SubtreeBuilder(PrimRef* prims, const Params& p) : prims_(prims), p_(p) {
    stack_.reserve(size_t(p.max_depth) + 2);
  }

  /// Builds task's subtree: its root into *root, the rest into region, whose first node has
  /// index index_base in the final array; returns the number of nodes written to region.
  uint32_t build(const Task& root_task, RtNode* root, RtNode* region, uint32_t index_base) {
    uint32_t used = 0;
    Task t = root_task;
    RtNode* node = root;
    stack_.clear();
    for (;;) {
      Task left, right;
      if (split(t, left, right)) {
        write_node(*node, t.bounds.box, index_base + used, 0);
        left.node = used, right.node = used + 1;
        used += 2;
        stack_.push_back(right);
        t = left;
      } else {
        write_node(*node, t.bounds.box, t.begin, t.end - t.begin);
        if (stack_.empty()) break;
        t = stack_.back();
        stack_.pop_back();
      }
      node = region + t.node;
    }
    return used;
  }

 private:
  /// Splits t into left and right (ranges, bounds, depth; their bounds come in empty) or
  /// returns false for a leaf.
  bool split(const Task& t, Task& left, Task& right) {
    const uint32_t count = t.end - t.begin;
    if (count <= uint32_t(p_.min_leaf) || t.depth >= p_.max_depth) return false;
    uint32_t mid;
    if (count <= kSweepMax) {
      if (!sweep(t, left.bounds, right.bounds, mid)) return false;
    } else {
      const int nb = count < kSmallNode ? std::min(p_.bins, kSmallBins) : p_.bins;
      Binner bn(t.bounds.cbox, nb);
      bins_.clear(nb);
      bins_.add(prims_, t.begin, t.end, bn);
      Split s = best_binned_split(bins_, nb);
      if (s.axis >= 0 && prefer_leaf(t, s, p_)) return false;
      mid = s.axis < 0 ? t.begin
                       : partition(prims_, t.begin, t.end, bn, s.axis, s.pos, left.bounds, right.bounds);
      if (mid == t.begin || mid == t.end) {
        // All centroids coincide: a leaf if small enough, else halves in primitive order.
        if (count <= uint32_t(p_.max_leaf)) return false;
        mid = t.begin + count / 2;
        left.bounds = right.bounds = Bounds{};
        bounds_of(prims_, t.begin, mid, left.bounds);
        bounds_of(prims_, mid, t.end, right.bounds);
      }
    }
    left.begin = t.begin, left.end = mid, left.depth = t.depth + 1;
    right.begin = mid, right.end = t.end, right.depth = t.depth + 1;
    return true;
  }

  /// Best of all two-way partitions of 2 to kExactMax primitives (the sweep sees only those
  /// that split a sorted order): unions of every subset are built up from smaller ones, and
  /// the left child is the set holding the first primitive. False when a leaf is cheaper.
  bool exact(const Task& t, Bounds& lb, Bounds& rb, uint32_t& mid) {
    static_assert(kExactMax == 3, "tables below are for subsets of 3");
    static constexpr uint8_t lowest[8] = {0, 0, 1, 0, 2, 0, 1, 0}, size[8] = {0, 1, 1, 2, 1, 2, 2, 3};
    const uint32_t n = t.end - t.begin, all = (1u << n) - 1;
    PrimRef* p = prims_ + t.begin;
    Box4 unions[1u << kExactMax];
    float area[1u << kExactMax];
    unions[0] = Box4::empty();
    for (uint32_t m = 1; m <= all; ++m) {
      unions[m] = unions[m & (m - 1)];
      unions[m].grow(p[lowest[m]]);
      area[m] = unions[m].half_area();
    }
    Split best;
    uint32_t best_mask = 0;
    for (uint32_t m = 1; m < all; m += 2) {
      const int k = size[m];
      float cost = area[m] * float(k) + area[all ^ m] * float(int(n) - k);
      if (cost < best.cost) best = {0, k, cost}, best_mask = m;
    }
    if (prefer_leaf(t, best, p_)) return false;
    PrimRef sorted[kExactMax];
    uint32_t l = 0, r = uint32_t(best.pos);
    for (uint32_t i = 0; i < n; ++i) sorted[(best_mask >> i) & 1 ? l++ : r++] = p[i];
    for (uint32_t i = 0; i < n; ++i) {
      p[i] = sorted[i];
      (i < uint32_t(best.pos) ? lb : rb).grow(p[i]);
    }
    mid = t.begin + uint32_t(best.pos);
    return true;
  }

  /// Exact SAH over the primitives sorted by centroid along each axis (ties by position),
  /// the three axes swept together; reorders the range to the best axis's order. False
  /// when a leaf is cheaper.
  bool sweep(const Task& t, Bounds& lb, Bounds& rb, uint32_t& mid) {
    const uint32_t n = t.end - t.begin;
    PrimRef* p = prims_ + t.begin;
    if (n <= kExactMax) return exact(t, lb, rb, mid);
    // Sorting network over (centroid, position) pairs; lane a of key[i] is element i's key
    // along axis a, so one network sorts all three axes. Pads sort last.
    F4 key[kSweepMax], pos[kSweepMax];
    const uint32_t width = n <= 4 ? 4 : 8;
    for (uint32_t i = 0; i < width; ++i) {
      key[i] = i < n ? centroid2(p[i]) : splat4(INFINITY);
      pos[i] = splat4(float(i));
    }
    auto order = [&](int i, int j) {
      M4 swap = less4(key[j], key[i]) | (equal4(key[j], key[i]) & less4(pos[j], pos[i]));
      F4 ki = select4(swap, key[j], key[i]), pi = select4(swap, pos[j], pos[i]);
      key[j] = select4(swap, key[i], key[j]), pos[j] = select4(swap, pos[i], pos[j]);
      key[i] = ki, pos[i] = pi;
    };
    // Batcher's odd-even merge sort networks (checked on all 0-1 inputs); ties go by
    // position, so the order is that of a stable sort.
    static constexpr uint8_t net4[5][2] = {{0, 2}, {1, 3}, {0, 1}, {2, 3}, {1, 2}};
    static constexpr uint8_t net8[19][2] = {{0, 2}, {1, 3}, {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6},
                                            {3, 7}, {0, 1}, {2, 3}, {4, 5}, {6, 7}, {2, 4}, {3, 5},
                                            {1, 4}, {3, 6}, {1, 2}, {3, 4}, {5, 6}};
    if (width == 4) {
      for (const auto& c : net4) order(c[0], c[1]);
    } else {
      for (const auto& c : net8) order(c[0], c[1]);
    }
    uint8_t perm[3][kSweepMax];
    for (uint32_t k = 0; k < n; ++k) {
      float f[4];
      store4(f, pos[k]);
      for (int a = 0; a < 3; ++a) perm[a][k] = uint8_t(f[a]);
    }
    F4 right_area[kSweepMax];
    Box4 a0 = Box4::empty(), a1 = a0, a2 = a0;
    for (uint32_t k = n - 1; k > 0; --k) {
      a0.grow(p[perm[0][k]]), a1.grow(p[perm[1][k]]), a2.grow(p[perm[2][k]]);
      right_area[k] = half_areas3(a0.extent(), a1.extent(), a2.extent());
    }
    a0 = a1 = a2 = Box4::empty();
    BestSplit3 best3;
    for (uint32_t k = 1; k < n; ++k) {
      a0.grow(p[perm[0][k - 1]]), a1.grow(p[perm[1][k - 1]]), a2.grow(p[perm[2][k - 1]]);
      F4 cost = half_areas3(a0.extent(), a1.extent(), a2.extent()) * splat4(float(k)) +
                right_area[k] * splat4(float(n - k));
      best3.offer(cost, float(k));
    }
    Split best = best3.pick();
    if (best.axis < 0 || prefer_leaf(t, best, p_)) return false;
    PrimRef sorted[kSweepMax];
    for (uint32_t i = 0; i < n; ++i) sorted[i] = p[perm[best.axis][i]];
    for (uint32_t i = 0; i < n; ++i) {
      p[i] = sorted[i];
      (i < uint32_t(best.pos) ? lb : rb).grow(p[i]);
    }
    mid = t.begin + uint32_t(best.pos);
    return true;
  }

  PrimRef* prims_;
  Params p_;
  BinSet bins_;
  std::vector<Task> stack_;
};

/// Pieces of per-primitive work over count primitives: a function of count alone.
size_t piece_count_for(size_t count) { return std::clamp<size_t>(count / 4096, 1, 64); }

/// Threads for a build over count primitives: one below kParallelMin.
unsigned build_threads(size_t count, int requested) {
  if (count < kParallelMin) return 1;
  return std::clamp(thread_count(requested), 1u, 64u);
}

/// Uninitialised array of trivially copyable T, advised for huge pages.
template <typename T>
class ScratchArray {
 public:
  explicit ScratchArray(size_t n) {
    size_t bytes = std::max<size_t>(n, 1) * sizeof(T);
    size_t align = bytes >= (size_t(1) << 20) ? size_t(2) << 20 : 64;
    bytes = (bytes + align - 1) & ~(align - 1);
    p_ = static_cast<T*>(std::aligned_alloc(align, bytes));
    if (!p_) throw std::bad_alloc();
    advise_huge_pages(p_, bytes);
  }
  ~ScratchArray() { std::free(p_); }
  ScratchArray(const ScratchArray&) = delete;
  ScratchArray& operator=(const ScratchArray&) = delete;
  T* data() const { return p_; }
  T& operator[](size_t i) const { return p_[i]; }

 private:
  T* p_;
};

/// Number of chunks for n primitives of a top-level node: a function of n alone, so the
/// partition (and so the tree) does not depend on the thread count.
uint32_t chunk_count(uint32_t n) { return std::max<uint32_t>(1, std::min<uint32_t>(64, n / kChunk)); }

}  // namespace

namespace {
BuiltTree build(size_t input, const Aabb* boxes, const std::function<Aabb(size_t)>* box_of,
                const BuildOptions& options);
}  // namespace

BuiltTree build_binned_sah(const std::vector<Aabb>& boxes, const BuildOptions& options) {
  return build(boxes.size(), boxes.data(), nullptr, options);
}

BuiltTree build_binned_sah(size_t count, const std::function<Aabb(size_t)>& box_of,
                           const BuildOptions& options) {
  return build(count, nullptr, &box_of, options);
}

void parallel_tasks(size_t count, int threads, size_t work, const std::function<void(size_t)>& body) {
  run_jobs(build_threads(work, threads), count, [&](size_t j, unsigned) { body(j); });
}

void parallel_ranges(size_t count, int threads, const std::function<void(size_t, size_t)>& body) {
  const size_t pieces = piece_count_for(count);
  run_jobs(build_threads(count, threads), pieces,
           [&](size_t j, unsigned) { body(count * j / pieces, count * (j + 1) / pieces); });
}

namespace {

/// The build over boxes[i], or box_of(i) where boxes is null.
BuiltTree build(size_t input, const Aabb* boxes, const std::function<Aabb(size_t)>* box_of,
                const BuildOptions& options) {
  BuiltTree tree;
  if (input == 0) return tree;
  if (input >= size_t(RT_INVALID) / 2 - 2) throw Error("BVH build", "too many primitives");
  const Params params{std::clamp(options.bins, 2, kMaxBins), std::max(1, options.max_leaf),
                      std::max(1, options.max_depth), std::clamp(options.min_leaf, 1, std::max(1, options.max_leaf))};
  const unsigned threads = build_threads(input, options.threads);
  // Work over every primitive at once is only worth waking threads for in large builds.
  const unsigned bulk_threads = input >= kBulkMin ? threads : 1;

  // Primitive references to the valid boxes: each piece of the input compacts its own part,
  // then the last references fill the holes (a fixed order, whatever the thread count).
  ScratchArray<PrimRef> prims(input);
  const size_t pieces = piece_count_for(input);
  std::vector<uint32_t> piece_count(pieces);
  std::vector<Bounds> piece_bounds(pieces);
  run_jobs(bulk_threads, pieces, [&](size_t j, unsigned) {
    size_t b = input * j / pieces, e = input * (j + 1) / pieces, k = b;
    Bounds bounds;
    for (size_t i = b; i < e; ++i) {
      const Aabb a = boxes ? boxes[i] : (*box_of)(i);
      if (!box_ok(a)) continue;
      PrimRef& p = prims[k++];
      const uint32_t id = uint32_t(i);
      float id_bits;
      std::memcpy(&id_bits, &id, 4);
      const F4 lo = make4(a.min.x, a.min.y, a.min.z, id_bits), hi = make4(a.max.x, a.max.y, a.max.z, 0.0f);
      store4(p.lo, lo);
      store4(p.hi, hi);
      bounds.grow(lo, hi);
    }
    piece_count[j] = uint32_t(k - b);
    piece_bounds[j] = bounds;
  });
  uint32_t n = 0;
  Task root{};
  for (size_t j = 0; j < pieces; ++j) n += piece_count[j], root.bounds.grow(piece_bounds[j]);
  if (n == 0) return tree;
  {
    auto piece_begin = [&](size_t j) { return input * j / pieces; };
    size_t hj = 0, h = piece_count[0], h_end = piece_begin(1);
    size_t sj = pieces - 1, s = piece_begin(sj) + piece_count[sj], s_begin = piece_begin(sj);
    for (;;) {
      while (h == h_end && ++hj < pieces) h = piece_begin(hj) + piece_count[hj], h_end = piece_begin(hj + 1);
      if (hj == pieces || h >= n) break;
      while (s == s_begin) --sj, s = piece_begin(sj) + piece_count[sj], s_begin = piece_begin(sj);
      prims[h++] = prims[--s];
    }
  }
  root.node = 0, root.begin = 0, root.end = n, root.depth = 1;

  // Top of the tree, level by level: binning and partitioning of every node are cut into
  // chunks that run in parallel; nodes of at most kSubtreeGrain primitives become subtrees.
  BigVector<RtNode> top(1);
  std::vector<Task> open, subtrees;
  const uint32_t grain = std::clamp(n / 16, kSubtreeGrainMin, kSubtreeGrain);
  (n > grain ? open : subtrees).push_back(root);
  struct Chunk {
    uint32_t task, begin, end, mid;
    Bounds left, right;
  };
  std::vector<Chunk> chunks;
  std::vector<BinSet> chunk_bins;
  std::vector<Binner> binners;
  std::vector<Split> splits;
  std::vector<uint32_t> first_chunk;
  while (!open.empty()) {
    chunks.clear();
    binners.clear();
    first_chunk.clear();
    size_t round_prims = 0;
    for (const Task& task : open) round_prims += task.end - task.begin;
    const unsigned round_threads = round_prims >= kBulkMin ? threads : 1;
    for (uint32_t t = 0; t < open.size(); ++t) {
      const Task& task = open[t];
      binners.emplace_back(task.bounds.cbox, params.bins);
      first_chunk.push_back(uint32_t(chunks.size()));
      uint32_t c = chunk_count(task.end - task.begin), len = task.end - task.begin;
      for (uint32_t k = 0; k < c; ++k) {
        Chunk chunk{};
        chunk.task = t;
        chunk.begin = task.begin + uint32_t(uint64_t(len) * k / c);
        chunk.end = task.begin + uint32_t(uint64_t(len) * (k + 1) / c);
        chunks.push_back(chunk);
      }
    }
    first_chunk.push_back(uint32_t(chunks.size()));
    chunk_bins.resize(chunks.size());
    run_jobs(round_threads, chunks.size(), [&](size_t i, unsigned) {
      const Chunk& c = chunks[i];
      chunk_bins[i].clear(params.bins);
      chunk_bins[i].add(prims.data(), c.begin, c.end, binners[c.task]);
    });
    splits.assign(open.size(), Split{});
    for (uint32_t t = 0; t < open.size(); ++t) {
      const Task& task = open[t];
      if (task.depth >= params.max_depth) continue;
      BinSet& bins = chunk_bins[first_chunk[t]];
      for (uint32_t i = first_chunk[t] + 1; i < first_chunk[t + 1]; ++i)
        bins.merge(chunk_bins[i], params.bins);
      splits[t] = best_binned_split(bins, params.bins);
      if (splits[t].axis >= 0 && prefer_leaf(task, splits[t], params)) splits[t].pos = -1;
    }
    run_jobs(round_threads, chunks.size(), [&](size_t i, unsigned) {
      Chunk& c = chunks[i];
      const Split& s = splits[c.task];
      if (s.axis >= 0 && s.pos > 0)
        c.mid = partition(prims.data(), c.begin, c.end, binners[c.task], s.axis, s.pos, c.left, c.right);
    });
    std::vector<Task> next;
    for (uint32_t t = 0; t < open.size(); ++t) {
      const Task& task = open[t];
      const Split& s = splits[t];
      const uint32_t count = task.end - task.begin;
      if (task.depth >= params.max_depth || s.pos < 0 || (s.axis < 0 && count <= uint32_t(params.max_leaf))) {
        write_node(top[task.node], task.bounds.box, task.begin, count);
        continue;
      }
      Task left{}, right{};
      uint32_t mid = task.begin;
      if (s.axis >= 0) {
        for (uint32_t i = first_chunk[t]; i < first_chunk[t + 1]; ++i) {
          mid += chunks[i].mid - chunks[i].begin;
          left.bounds.grow(chunks[i].left);
          right.bounds.grow(chunks[i].right);
        }
        // Swap the right primitives left of mid with the left primitives right of it.
        uint32_t ci = first_chunk[t], cj = first_chunk[t];
        uint32_t i = 0, j = 0, i_end = 0, j_end = 0;
        for (;;) {
          while (i == i_end && ci < first_chunk[t + 1]) {
            const Chunk& c = chunks[ci++];
            i = c.mid, i_end = std::max(c.mid, std::min(c.end, mid));
          }
          while (j == j_end && cj < first_chunk[t + 1]) {
            const Chunk& c = chunks[cj++];
            j = std::max(c.begin, mid), j_end = std::max(j, c.mid);
          }
          if (i == i_end || j == j_end) break;
          uint32_t m = std::min(i_end - i, j_end - j);
          std::swap_ranges(&prims[i], &prims[i] + m, &prims[j]);
          i += m, j += m;
        }
      }
      if (mid == task.begin || mid == task.end) {
        mid = task.begin + count / 2;  // all centroids coincide: halves in primitive order
        left.bounds = right.bounds = Bounds{};
        bounds_of(prims.data(), task.begin, mid, left.bounds);
        bounds_of(prims.data(), mid, task.end, right.bounds);
      }
      uint32_t first = uint32_t(top.size());
      write_node(top[task.node], task.bounds.box, first, 0);
      top.emplace_back();
      top.emplace_back();
      left.node = first, left.begin = task.begin, left.end = mid, left.depth = task.depth + 1;
      right.node = first + 1, right.begin = mid, right.end = task.end, right.depth = task.depth + 1;
      for (const Task& c : {left, right}) (c.end - c.begin > grain ? next : subtrees).push_back(c);
    }
    open.swap(next);
  }

  std::sort(subtrees.begin(), subtrees.end(), [](const Task& a, const Task& b) { return a.begin < b.begin; });
  // Final layout: the top nodes, then each subtree's nodes, the subtrees in the order of their
  // primitive ranges. One thread builds them in that order straight into place.
  if (threads == 1) {
    reserve_huge(tree.nodes, top.size() + size_t(n) * 2);
    tree.nodes = top;
    SubtreeBuilder builder(prims.data(), params);
    for (const Task& t : subtrees) {
      const size_t first = tree.nodes.size();
      tree.nodes.resize(first + size_t(t.end - t.begin) * 2);
      uint32_t used = builder.build(t, &tree.nodes[t.node], tree.nodes.data() + first, uint32_t(first));
      tree.nodes.resize(first + used);
    }
  } else {
    // In parallel, largest first, each appended to its thread's scratch array, then copied.
    std::vector<std::unique_ptr<ScratchArray<RtNode>>> arenas;
    for (unsigned w = 0; w < std::min<size_t>(threads, subtrees.size()); ++w)
      arenas.push_back(std::make_unique<ScratchArray<RtNode>>(size_t(n) * 2));
    std::vector<uint32_t> arena_used(arenas.size(), 0);
    struct Placed {
      uint32_t arena, first, count;
    };
    std::vector<Placed> placed(subtrees.size());
    std::vector<uint32_t> by_size(subtrees.size());
    for (uint32_t i = 0; i < by_size.size(); ++i) by_size[i] = i;
    std::sort(by_size.begin(), by_size.end(), [&](uint32_t a, uint32_t b) {
      uint32_t na = subtrees[a].end - subtrees[a].begin, nb = subtrees[b].end - subtrees[b].begin;
      return na != nb ? na > nb : subtrees[a].begin < subtrees[b].begin;
    });
    run_jobs(threads, by_size.size(), [&](size_t k, unsigned w) {
      uint32_t i = by_size[k];
      const Task& t = subtrees[i];
      SubtreeBuilder builder(prims.data(), params);
      uint32_t first = arena_used[w];
      uint32_t count = builder.build(t, &top[t.node], arenas[w]->data() + first, 0);
      placed[i] = {w, first, count};
      arena_used[w] += count;
    });
    std::vector<uint32_t> offset(subtrees.size());
    size_t total = top.size();
    for (size_t i = 0; i < subtrees.size(); ++i) offset[i] = uint32_t(total), total += placed[i].count;
    reserve_huge(tree.nodes, total);
    tree.nodes.resize(total);
    std::copy(top.begin(), top.end(), tree.nodes.begin());
    run_jobs(bulk_threads, subtrees.size(), [&](size_t i, unsigned) {
      RtNode& root_node = tree.nodes[subtrees[i].node];
      if (root_node.count == 0) root_node.left_first += offset[i];
      const RtNode* src = arenas[placed[i].arena]->data() + placed[i].first;
      RtNode* dst = tree.nodes.data() + offset[i];
      for (uint32_t k = 0; k < placed[i].count; ++k) {
        dst[k] = src[k];
        if (dst[k].count == 0) dst[k].left_first += offset[i];
      }
    });
  }
  reserve_huge(tree.order, n);
  tree.order.resize(n);
  run_jobs(bulk_threads, pieces, [&](size_t j, unsigned) {
    for (size_t k = size_t(n) * j / pieces, e = size_t(n) * (j + 1) / pieces; k < e; ++k)
      tree.order[k] = prims[k].id;
  });
  return tree;
}

}  // namespace

namespace {

/// Adds node n at depth d to the statistics; `cost` sums the unnormalised SAH terms.
void account_node(const RtNode& n, int d, BuildStats& s, double& cost) {
  s.depth = std::max(s.depth, d);
  double area = node_box(n).half_area();
  if (n.count > 0) {
    s.leaves++;
    s.max_leaf_size = std::max(s.max_leaf_size, size_t(n.count));
    cost += kIntersectCost * area * n.count;
  } else {
    cost += kTraversalCost * area;
  }
}

/// The SAH cost relative to the root's area.
void finish_stats(Span<RtNode> nodes, BuildStats& s, double cost) {
  double root_area = node_box(nodes[0]).half_area();
  s.sah_cost = root_area > 0 ? cost / root_area : cost;
}

/// tree_stats by traversal from the root: any tree whose nodes are reachable in finite time.
BuildStats stats_by_traversal(Span<RtNode> nodes) {
  BuildStats s;
  s.nodes = nodes.size();
  std::vector<std::pair<uint32_t, int>> stack{{0, 1}};
  double cost = 0;
  while (!stack.empty()) {
    auto [i, d] = stack.back();
    stack.pop_back();
    const RtNode& n = nodes[i];
    account_node(n, d, s, cost);
    if (n.count == 0) {
      stack.push_back({n.left_first, d + 1});
      stack.push_back({n.left_first + 1, d + 1});
    }
  }
  finish_stats(nodes, s, cost);
  return s;
}

}  // namespace

BuildStats tree_stats(Span<RtNode> nodes) {
  if (nodes.empty()) return BuildStats{};
  // One pass in index order, valid when every child pair follows its parent and is
  // referenced once (the builders' layout); anything else takes the traversal.
  const size_t count = nodes.size();
  ScratchArray<uint8_t> depth(count);
  std::memset(depth.data(), 0, count);
  depth[0] = 1;
  BuildStats s;
  s.nodes = count;
  double cost = 0;
  for (size_t i = 0; i < count; ++i) {
    const RtNode& n = nodes[i];
    const int d = depth[i];
    if (d == 0) continue;  // unreachable
    account_node(n, d, s, cost);
    if (n.count > 0) continue;
    const size_t l = n.left_first;
    if (l <= i || l + 1 >= count || depth[l] != 0 || depth[l + 1] != 0 || d >= 255)
      return stats_by_traversal(nodes);
    depth[l] = depth[l + 1] = uint8_t(d + 1);
  }
  finish_stats(nodes, s, cost);
  return s;
}

}  // namespace clrt
