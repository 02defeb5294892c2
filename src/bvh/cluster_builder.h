#pragma once
/// The fast quality's BLAS build: binned SAH over Morton cells of a few primitives.
#include <cstddef>
#include <functional>

#include "sah_builder.h"

namespace clrt {

/// Sorts the primitives along a Morton curve by their box centres (morton_sorted) and cuts the
/// order into clusters as a linear BVH would (Lauterbach et al. 2009; Karras 2012): a range
/// of more than `cluster_size` primitives splits where the highest differing code bit flips
/// (in the middle when all codes are equal), so each cluster is a cell of the implicit octree,
/// compact in space. The binned SAH builder then builds over the clusters' boxes, each
/// cluster one leaf: a hierarchical LBVH turned around, SAH at the top and Morton cells at the
/// bottom (Pantaleoni & Luebke, "HLBVH", HPG 2010). Its top-down work sees a fraction of the
/// primitives. Primitives with empty or non-finite boxes are left out; box_of is called once
/// per primitive, from several threads. Same canonical tree as build_binned_sah (leaves of up
/// to cluster_size primitives), the same for every thread count.
BuiltTree build_clustered_sah(size_t count, const std::function<Aabb(size_t)>& box_of, const BuildOptions& options,
                              uint32_t cluster_size);

}  // namespace clrt
