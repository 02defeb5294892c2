#pragma once
/// The 32-bit index limits of the flattened arrays, in one place: the builders and World check
/// counts against them, and the relations that keep every valid index clear of the sentinels
/// (RT_INVALID = miss, RT_WALK_POP / RT_WALK_DONE = walk markers) are checked at compile time.
#include <cstdint>

#include "rt_types.h"

namespace clrt {

/// Triangles in one BLAS: its nodes (at most 2 n - 1) then stay below the walk sentinels.
constexpr uint64_t kMaxBlasTriangles = uint64_t(RT_INVALID) / 2 - 1;
/// BLAS nodes of a whole scene: absolute node indices stay below RT_WALK_POP.
constexpr uint64_t kMaxSceneNodes = uint64_t(RT_INVALID) - 2;
/// BLAS triangles of a whole scene: triangle slots differ from RT_INVALID.
constexpr uint64_t kMaxSceneTriangles = uint64_t(RT_INVALID) - 1;

static_assert(2 * kMaxBlasTriangles - 1 < kMaxSceneNodes, "one BLAS's nodes fit the scene's node indices");
static_assert(kMaxSceneNodes - 1 < uint64_t(RT_WALK_POP) && uint64_t(RT_WALK_POP) < uint64_t(RT_WALK_DONE),
              "node indices differ from both walk sentinels");
static_assert(kMaxSceneTriangles - 1 < uint64_t(RT_INVALID), "triangle slots differ from the miss value");
static_assert(kMaxBlasTriangles - 1 < uint64_t(RT_INVALID), "prim ids differ from the miss value");

}  // namespace clrt
