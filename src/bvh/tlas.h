#pragma once
/// Top-level acceleration structure over instance world boxes, rebuilt whenever instances move.
#include <clrt/names.h>
#include <clrt/types.h>
#include <string>
#include <vector>

#include "core/mat4.h"
#include "sah_builder.h"

namespace clrt {


/// Flat TLAS: nodes rooted at 0; leaves refer to ranges of order (instance indices).
/// Empty when there are no (non-empty) instances.
struct Tlas {
  BigVector<RtNode> nodes;
  std::vector<uint32_t> order;
  double build_ms = 0;
};

/// Nodes, leaves, depth, SAH cost (tree_stats) and build time of a TLAS, computed when asked:
/// a per-frame rebuild does not spend 3% of its time on them (the swarm's 10,000 instances,
/// clrt bench).
BuildStats tlas_stats(const Tlas& tlas);

/// Builds a TLAS over instance world boxes (empty boxes are left out). The binned builder
/// makes leaves of up to 2 instances; PLOC makes leaves of one and falls back to the binned
/// builder when its tree is deeper than RT_MAX_DEPTH.
Tlas build_tlas(const std::vector<Aabb>& boxes, TlasBuilder builder);

/// PLOC (Meister & Bittner, "Parallel locally-ordered clustering for bounding volume
/// hierarchy construction", 2018): clusters start as the primitives in Morton order; each
/// round every cluster finds the neighbour within `radius` places on either side whose union
/// with it has the smallest surface area (ties: the lower index), mutual nearest neighbours
/// merge, and the survivors keep their order. Each pair's distance is computed once, for
/// both of its clusters. Leaves hold one primitive.
BuiltTree build_ploc(const std::vector<Aabb>& boxes, int radius = 16);

/// World box of an instance: bit for bit Mat4::transform_box (the 8 transformed corners,
/// each rounded outward by one float step) at a fraction of its cost. Per output axis the
/// corner sum is smallest (largest) where each term is, because rounded multiplication and
/// addition are monotonic, so only the two extreme sums are formed and rounded.
Aabb instance_world_box(const Mat4& world_from_object, const Aabb& object_box);
/// The tighter world box of an instance whose BLAS has the wide root `root`: the union of
/// instance_world_box over the root's child boxes (which contain all of its triangles), so a
/// rotated instance is not boxed by its rotated bounding box's corners.
Aabb instance_world_box(const Mat4& world_from_object, const RtWideNode& root);

}  // namespace clrt
