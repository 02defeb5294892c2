#pragma once
/// .clrt files: a built world (scene description, meshes, every BLAS) in one binary file, so
/// tracing commands skip loading OBJ files and building. Layout:
///   header  magic "CLRTSCN\\0", format version, layout version (RT_LAYOUT_VERSION), byte-order
///           mark 0x01020304, sizeof(RtNode/RtTriangle/RtInstance), section count, payload
///           bytes, XXH3-64 checksum of the payload (xxHash)
///   payload sections {uint32 tag, uint32 reserved, uint64 bytes, bytes...}: the scene as JSON
///           (instances with their double matrices, camera, lights, materials), then per mesh
///           positions, indices, corner normals, corner uvs, BLAS nodes, BLAS triangles,
///           wide BVH nodes, triangle packets (format version 3: version 2 with the FNV-1a
///           checksum is refused, saying to rebuild). Loading maps the file and copies each
///           section once, into its array.
/// No pointers; all integers little-endian. The TLAS is rebuilt on load (it is per frame).
#include <memory>
#include <string>

#include "world.h"

namespace clrt {

/// Version of the shared struct layouts (kernels/rt_types.h); bump on any change.
constexpr uint32_t kLayoutVersion = 3;  // 2: RtWideNode, RtTriPacket, RtInstance.wide_root; 3: RtWideNode.meta order rows

/// Writes a built world; throws Error for glTF scenes with node animation or embedded textures,
/// which the format does not hold.
void save_world(const World& world, const std::string& path);
/// Loads a .clrt file; truncated, corrupt, foreign-endian or other-version files are
/// rejected with Error(path, what).
/// The scene section is checked as parse_scene checks a scene file (camera, lights, colours,
/// mirror, motion, transforms, limits); those errors name the .clrt file too, and so do later
/// ones about the loaded scene (its Scene::path becomes `path`).
std::unique_ptr<World> load_world(const std::string& path, const WorldOptions& options = {});

/// What a scene renders, as 16 hex digits independent of where its files lie: XXH3-64 over
/// the scene section of a .clrt file less its paths (a texture and a per-frame file pattern
/// count by file name), then each mesh's positions, indices, corner normals and uvs as loaded. A scene file, its copy in another
/// directory and its .clrt file hash alike; tile renders record it so stitching can compare.
std::string scene_hash(const SceneDesc& scene);

/// Rewrites the header of .clrt file bytes so that its payload size and checksum match the
/// payload that follows it (bytes shorter than the header are left alone). For tests and the
/// fuzz harness: after editing a section (say the scene JSON), reseal so the loader gets past
/// the size and checksum checks to the checks behind them.
void reseal_clrt(std::string& bytes);

}  // namespace clrt
