#pragma once
/// The spatial-split BVH builder (SBVH: Stich, Friedrich & Dietrich, "Spatial splits in
/// bounding volume hierarchies", HPG 2009) behind the high build quality. It produces the same
/// canonical flat tree as build_binned_sah, except that a triangle may sit in several leaves:
/// `order` may hold a primitive index more than once, and the leaf boxes are the boxes of the
/// triangles' parts clipped to their node, not of the whole triangles.
#include <cstddef>
#include <functional>

#include "core/vec.h"
#include "sah_builder.h"

namespace clrt {

/// Counts of a spatial-split build (for the bench and info).
struct SpatialStats {
  size_t triangles = 0;   ///< triangles with a box (the references before any split)
  size_t references = 0;  ///< leaf slots of the tree (references after the splits)
  size_t spatial_splits = 0, object_splits = 0;
};

/// Builds over count triangles; triangle_of(i, v) writes triangle i's corners to v[0..2] and
/// returns false for a triangle to leave out (zero area, non-finite). Each node takes the
/// cheapest of the binned object split (32 bins on the centroids, 8 below 32 references), the
/// spatial split (16 equal slabs of the node box per axis, 8 below 256 references, none below
/// 16; a straddling triangle is split exactly at each plane, its edges' crossings computed in
/// double and rounded outwards, so the parts' boxes cover the triangle) and a leaf. Spatial
/// splits are tried only where the object split's children overlap by more than 1e-3 of the
/// root's area, references that gain nothing by splitting are kept whole (Stich's
/// unsplitting), nodes of at most 256 references are finished by build_binned_sah over their
/// references' boxes, and the references never exceed options.max_references times the triangles
/// (each subtree gets a share of the budget by its size, so the tree does not depend on the
/// thread count). The top levels are split level by level, each level's nodes at once on the
/// builder's pool; the subtrees below them are built on the pool's threads.
BuiltTree build_spatial_sah(size_t count, const std::function<bool(size_t, Vec3*)>& triangle_of,
                            const BuildOptions& options = {}, SpatialStats* stats = nullptr);

}  // namespace clrt
