#pragma once
/// Morton (Z-order) sorting of boxes by their centres (Morton 1966; Lauterbach et al., "Fast
/// BVH construction on GPUs", 2009), for the builders that cluster neighbours along the curve:
/// PLOC over instances and the fast quality's triangle clusters.
#include <cstdint>
#include <vector>

#include "core/aabb.h"

namespace clrt {

/// 30-bit Morton code of a point normalised to [0, 1]^3 (10 bits per axis, clamped).
uint32_t morton30(Vec3 p);

/// The boxes that are box_ok as keys code << 32 | index, code the 30-bit Morton code of the
/// box centre within the bounds of those centres, sorted by code; equal codes keep index
/// order (a stable sort: three counting passes of 10 bits). `threads` as BuildOptions::threads;
/// the order does not depend on it.
std::vector<uint64_t> morton_sorted(const std::vector<Aabb>& boxes, int threads = 1);

}  // namespace clrt
