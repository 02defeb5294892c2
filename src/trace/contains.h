#pragma once
/// Inside tests over a tracer's all-hits query (Device::contains).
#include <clrt/types.h>
#include <cstddef>
#include <cstdint>

#include "tracer.h"

namespace clrt {

/// Whether each of `count` points (x, y, z floats) lies inside a closed mesh of the scene the
/// tracer holds: for each instance, the parity of its hits along kContainsDirections fixed
/// directions from the point, and the majority of those votes. Per instance, so overlapping
/// closed meshes do not cancel; by majority, so one ray through a shared edge (two hits at one
/// t), a crack or a hole spoils one vote and not the answer. masks.per_ray: one per point.
void contains_points(Tracer& tracer, const float* points, size_t count, uint8_t* inside, const RayMasks& masks);

}  // namespace clrt
