#pragma once
/// The wide layout: canonical binary trees collapsed into 8-wide nodes (RtWideNode) and BLAS
/// leaves packed into 4-triangle packets (RtTriPacket), for the SIMD walk of
/// kernels/rt_trace_wide.h.
#include <clrt/names.h>
#include <clrt/types.h>
#include <string>
#include <vector>

#include "sah_builder.h"

namespace clrt {

/// A collapsed tree; for a BLAS also its triangle packets. Root at node 0; children after
/// their parents. Empty when the binary tree is.
struct WideTree {
  BigVector<RtWideNode> nodes;
  BigVector<RtTriPacket> packets;
};

/// The leaf size in a lane's meta word (0: an inner child).
inline uint32_t leaf_size(uint32_t meta) { return meta & RT_LEAF_MASK; }

/// Writes a node's order rows (RtWideNode.meta) from its lane boxes: per octant, the used
/// lanes sorted by box centre along the octant's diagonal, empty lanes last.
void order_lanes(RtWideNode& node);

/// Figures of a wide tree (the collapse's product).
struct WideStats {
  size_t nodes = 0, leaves = 0, packets = 0, lanes_used = 0;
  int depth = 0;
  double sah_cost = 0;  ///< node and packet tests per ray relative to the root box (unit costs)
};

/// Greedy SAH collapse (Wald et al., Embree 2014; Pinto, "Fast BVH Construction on GPUs",
/// collapse by surface area): a wide node starts from the children of a binary node and opens
/// the inner child of largest surface area until it has `width` children or none can be
/// opened. A binary subtree of at most 2 * RT_PACKET triangles becomes one leaf (a packet test
/// costs what one triangle test does; two packets beat a node of small leaves, measured). Leaves keep the triangles' leaf order; packets store
/// each lane's slot in `tris`. width in 2..RT_WIDTH (lanes past it stay empty: for
/// measurement; the default is the layout's width). Trees of 65536 binary nodes or more are
/// collapsed in parallel (threads as BuildOptions::threads): the wide nodes above subtrees of
/// about a 64th of the triangles first, then those subtrees as tasks, each into its own arrays,
/// appended in a fixed order, so the result does not depend on the thread count.
WideTree collapse_blas(const BigVector<RtNode>& nodes, const BigVector<RtTriangle>& tris,
                       int width = RT_WIDTH, int threads = 0);
/// The same over a TLAS, into out (whose capacity is reused frame after frame): leaves are the
/// binary leaves, ranges of the instance array.
void collapse_tlas(const BigVector<RtNode>& nodes, BigVector<RtWideNode>& out, int width = RT_WIDTH);

/// Recomputes every lane box bottom-up and the packets' vertices from the triangles (which
/// moved, same topology); the wide tree's shape is kept, as refit keeps the binary one's.
void refit_wide(WideTree& tree, const BigVector<RtTriangle>& tris);

/// The compressed layout: each wide node's child boxes quantised to 8 bits per plane, rounded
/// outwards so that the box the walk decodes (o + step * q, in float) contains the child's;
/// children, meta words and packets are the wide node's. Writes nodes [first, first + count) of
/// `in` into the same places of `out` (sized like `in`).
void quantize_wide(const RtWideNode* in, size_t first, size_t count, BigVector<RtQuantNode>& out);

/// Nodes, leaves, lanes, depth and SAH cost of a wide tree (root box = union of root lanes).
WideStats wide_stats(const BigVector<RtWideNode>& nodes);

/// Checks stored wide arrays (a .clrt file) so that traversal cannot leave them: children in
/// range, after their parent and with one parent each, empty lanes empty, leaves inside the
/// packet array, packet lanes naming triangle slots below tri_count and primitives below
/// mesh_triangles, depth within RT_MAX_DEPTH. Throws Error(where, ...).
void validate_wide(Span<RtWideNode> nodes, Span<RtTriPacket> packets, size_t tri_count, size_t mesh_triangles,
                   const std::string& where);
inline void validate_wide(const WideTree& tree, size_t tri_count, size_t mesh_triangles, const std::string& where) {
  validate_wide(tree.nodes, tree.packets, tri_count, mesh_triangles, where);
}

}  // namespace clrt
