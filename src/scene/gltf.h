#pragma once
/// glTF 2.0 scenes (.gltf with external or embedded base64 buffers, .glb), read with TinyGLTF:
/// one clrt mesh per triangle primitive, one instance per node that draws it, node
/// animation as keyframed node chains, the pbrMetallicRoughness base colour and texture, the
/// node graph's perspective cameras and KHR_lights_punctual lights (docs/formats.md).
#include <string>

#include "scene.h"

namespace clrt {

/// Loads a glTF file. `camera`: index among the perspective cameras met in a depth-first walk
/// of the scene's nodes (-1: the first, else the bounds are framed as for a bare .obj). What is
/// left out is named in Scene::load_note. Throws Error("file: glTF path: what") on anything
/// malformed: bad GLB chunks, fields clrt reads of the wrong type (which TinyGLTF would skip;
/// gltf_check.h), accessors or views out of bounds, indices past the vertex count,
/// sizes that overflow, non-finite values, node cycles, missing buffers or images, required
/// extensions clrt does not support.
SceneDesc load_gltf(const std::string& path, const CameraChoice& camera = {});

/// Parses glTF from memory as if read from `path` (binary when it starts with the GLB magic),
/// external files resolved next to `path`. Exposed for tests and the fuzzer.
SceneDesc parse_gltf(const std::string& data, const std::string& path, const CameraChoice& camera = {});

}  // namespace clrt
