#pragma once
/// The shading arrays of a world at its current time, in the slot orders of SceneBuffers:
/// attributes per triangle slot, materials and world_from_object per instance slot, lights,
/// texels; and which shading features (kernel switches) the scene uses.
#include <array>
#include <map>
#include <string>
#include <vector>

#include "world/world.h"

namespace clrt {

struct ShadeBuffers {
  std::vector<RtTriAttrib> attribs;      ///< empty when no mesh has normals or uvs
  std::vector<RtMaterial> materials;     ///< per instance slot
  std::vector<float> world_from_object;  ///< 12 per instance slot
  std::vector<RtLight> lights;
  bool normals = false, textures = false, mirror = false;  ///< the texels are the world's (World::textures)
  /// -D switches for the render kernels beyond the trace variant.
  std::vector<std::string> defines() const;
  std::string describe() const;
};

/// The shading features alone (normals, textures, mirror) and the lights: what describe() and
/// defines() read, without the per-triangle and per-instance arrays.
ShadeBuffers shade_features(const World& world);

/// Builds the shading arrays.
ShadeBuffers make_shade_buffers(const World& world);

/// Refreshes the per-instance-slot arrays after World::set_time (the TLAS order changes).
void update_shade_buffers(const World& world, ShadeBuffers& sb);

/// Refreshes what the lights and materials edits change (World::lights_version and
/// materials_version): the lights and whether any instance mirrors; attributes and textures stay.
void update_shading(const World& world, ShadeBuffers& sb);

}  // namespace clrt
