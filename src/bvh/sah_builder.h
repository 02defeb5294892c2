#pragma once
/// The shared top-down binned SAH builder (Wald, "On fast construction of SAH-based bounding
/// volume hierarchies", 2007; series part 3), used for BLASes over triangles and for the
/// binned TLAS over instances. It produces the canonical flat tree: RtNode records, root at 0,
/// children of an inner node in a pair (left_first, left_first + 1), leaves referring to a
/// range of the returned primitive order.
#include <cstdint>
#include <vector>

#include "core/aabb.h"
#include "rt_types.h"

namespace clrt {

/// SAH constants: cost of one node visit and of one primitive test (relative units).
constexpr float kTraversalCost = 1.0f;
constexpr float kIntersectCost = 1.0f;

struct BuildOptions {
  int bins = 16;      ///< bins per axis
  int max_leaf = 8;   ///< split even when SAH prefers a leaf above this many primitives
  int max_depth = RT_MAX_DEPTH;  ///< root is depth 1; never deeper than the traversal stack
};

/// Statistics of a built tree (tree_stats computes them from the nodes).
struct BuildStats {
  size_t nodes = 0, leaves = 0, max_leaf_size = 0;
  int depth = 0;
  double sah_cost = 0;  ///< expected cost per ray relative to the root box (kTraversalCost units)
  double build_ms = 0;
};

struct BuiltTree {
  std::vector<RtNode> nodes;
  std::vector<uint32_t> order;  ///< primitive index for each leaf slot
};

/// Builds over primitive boxes; centroids are the boxes' centres. Primitives with empty or
/// non-finite boxes are left out (they are not in order).
BuiltTree build_binned_sah(const std::vector<Aabb>& boxes, const BuildOptions& options = {});

/// Nodes, leaves, depth and SAH cost of a tree rooted at node 0 of a flat array.
BuildStats tree_stats(const std::vector<RtNode>& nodes);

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
void refit_tree(std::vector<RtNode>& nodes, LeafBox leaf_box) {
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
