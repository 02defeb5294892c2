#pragma once
/// The glTF checks TinyGLTF leaves out. TinyGLTF 2.7 reads a value of the wrong type (an object
/// where an array belongs, a string or 1.5 where an index belongs, an index past 2^31) as if it
/// were absent or wraps it, so a mesh, primitive, node, accessor, buffer view, buffer or image
/// vanishes or changes without a word. This pass types, in the JSON itself and before TinyGLTF
/// reads it, every field the loader reads; fields clrt does not read (names, extras, bounds,
/// filters) are left to TinyGLTF.
#include <string>
#include <string_view>

namespace clrt {

/// Checks the glTF JSON `text` (a .gltf file, or a GLB's JSON chunk when `glb`) of file `path`.
/// Throws Error("path: JSON path: what"), e.g. "scene.gltf: meshes[0].primitives: not an
/// array". Text that is not JSON is left to TinyGLTF, which says where it fails.
void check_gltf_fields(std::string_view text, bool glb, const std::string& path);

}  // namespace clrt
