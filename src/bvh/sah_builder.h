#pragma once
/// The shared top-down binned SAH builder (Wald, "On fast construction of SAH-based bounding
/// volume hierarchies", 2007; series part 3), used for BLASes over triangles and for the
/// binned TLAS over instances. It produces the canonical flat tree: RtNode records, root at 0,
/// children of an inner node in a pair (left_first, left_first + 1) at larger indices than
/// their parent, leaves referring to a range of the returned primitive order.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

#include "core/aabb.h"
#include "core/big_array.h"
#include "core/span.h"
#include "core/build_quality.h"
#include "rt_types.h"

namespace clrt {

/// SAH constants: cost of one node visit and of one primitive test (relative units).
constexpr float kTraversalCost = 1.0f;
constexpr float kIntersectCost = 1.0f;

struct BuildOptions {
  BuildQuality quality = BuildQuality::medium;  ///< read by Blas::build (the TLAS is binned)
  int bins = 16;                 ///< bins per axis (2 to 64)
  int max_leaf = 8;              ///< split even when SAH prefers a leaf above this many primitives
  int min_leaf = 1;              ///< never split nodes of this many primitives or fewer
  int max_depth = RT_MAX_DEPTH;  ///< root is depth 1; never deeper than the traversal stack
  /// Threads to build with: 0 for all cores; builds of fewer than 8192 primitives use one. The
  /// tree does not depend on it.
  int threads = 0;
  /// High quality: the references (leaf slots) never exceed this many times the triangles.
  double max_references = 1.5;
};

/// Statistics of a built tree (tree_stats computes them from the nodes).
struct BuildStats {
  size_t nodes = 0, leaves = 0, max_leaf_size = 0;
  int depth = 0;
  double sah_cost = 0;  ///< expected cost per ray relative to the root box (kTraversalCost units)
  double build_ms = 0;
};

struct BuiltTree {
  BigVector<RtNode> nodes;
  std::vector<uint32_t> order;  ///< primitive index for each leaf slot
};

/// Builds over primitive boxes; centroids are the boxes' centres. Primitives with empty or
/// non-finite boxes are left out (they are not in order). Nodes are split by binned SAH
/// (Wald 2007: one pass bins the centroids along all three axes; 8 bins below 32
/// primitives), nodes of at most 8 primitives by the exact SAH sweep over their sorted
/// centroids (every partition for 3 or fewer), and a node whose centroids all coincide at its
/// middle when it holds more than max_leaf primitives. The top levels are binned and
/// partitioned in chunks shared by the threads; the subtrees below are built in parallel into
/// separate arrays and appended in primitive order, so the tree is the same for every thread
/// count and run.
BuiltTree build_binned_sah(const std::vector<Aabb>& boxes, const BuildOptions& options = {});

/// The same over count primitives whose boxes box_of(i) gives; it is called once per
/// primitive, from several threads at once, so callers need not store the boxes.
BuiltTree build_binned_sah(size_t count, const std::function<Aabb(size_t)>& box_of,
                           const BuildOptions& options = {});

/// Runs body(begin, end) over consecutive pieces of [0, count) on the threads the builder
/// would use for count primitives (options.threads; one thread for small counts).
void parallel_ranges(size_t count, int threads, const std::function<void(size_t, size_t)>& body);

/// Runs body(i) for i in [0, count) on the threads a build over `work` primitives would use
/// (options.threads); the caller's thread takes part.
void parallel_tasks(size_t count, int threads, size_t work, const std::function<void(size_t)>& body);

/// Asks the kernel to back [p, p + bytes) with transparent huge pages (Linux; a no-op
/// elsewhere and for small ranges). Call it before the memory is first touched: where a
/// 4 KiB page fault is expensive (virtual machines), first touch dominates large builds.
void advise_huge_pages(const void* p, size_t bytes);

/// Reserves capacity for n elements and advises huge pages for it; for large output arrays.
template <typename T, typename A>
void reserve_huge(std::vector<T, A>& v, size_t n) {
  if (v.capacity() >= n) return;
  v.reserve(n);
  advise_huge_pages(v.data() + v.size(), (v.capacity() - v.size()) * sizeof(T));
}

/// Nodes, leaves, depth and SAH cost of a tree rooted at node 0 of a flat array (one pass in
/// index order when children follow their parents, else a traversal).
BuildStats tree_stats(Span<RtNode> nodes);

/// Box of a node as an Aabb.
inline Aabb node_box(const RtNode& n) {
  Aabb b;
  b.min = {n.min_x, n.min_y, n.min_z};
  b.max = {n.max_x, n.max_y, n.max_z};
  return b;
}
inline void set_node_box(RtNode& n, const Aabb& b) {
  n.min_x = b.min.x, n.min_y = b.min.y, n.min_z = b.min.z;
  n.max_x = b.max.x, n.max_y = b.max.y, n.max_z = b.max.z;
}

/// Recomputes every node box bottom-up from leaf boxes given by leaf_box(first, count)
/// (series part 4). Relies on children having larger indices than their parents.
template <typename LeafBox>
void refit_tree(BigVector<RtNode>& nodes, LeafBox leaf_box) {
  for (size_t i = nodes.size(); i-- > 0;) {
    RtNode& n = nodes[i];
    if (n.count > 0) {
      set_node_box(n, leaf_box(n.left_first, n.count));
    } else {
      Aabb b = node_box(nodes[n.left_first]);
      b.grow(node_box(nodes[n.left_first + 1]));
      set_node_box(n, b);
    }
  }
}

}  // namespace clrt
