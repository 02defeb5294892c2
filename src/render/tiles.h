#pragma once
/// Renders split into tiles and assembled again: what a tile render records beside its PNG
/// (`<png>.tile.json`), and the stitching that checks the tiles belong together and cover the
/// image exactly once before writing it.
#include <string>
#include <vector>

#include "render.h"

namespace clrt {

/// The sidecar of a tile PNG: everything that decides its pixels, and where it goes.
struct TileInfo {
  std::string scene;                              ///< scene path as given (for messages; not compared)
  std::string scene_hash;                         ///< scene_hash() of the scene as loaded (compared)
  std::string device;                             ///< tracer that rendered it (for messages; not compared)
  int width = 0, height = 0, spp = 1, depth = 3;  ///< the whole image's settings
  uint32_t seed = 1;
  std::string layout, tlas;  ///< BVH layout and TLAS builder (an edge ray's triangle may differ)
  int frame = 0;
  PixelRect tile;  ///< the rectangle of the whole image the PNG holds
};

/// `<png>.tile.json`.
std::string tile_sidecar_path(const std::string& png);
/// The sidecar's JSON text.
std::string tile_info_json(const TileInfo& info);
/// Reads and checks a sidecar: every key present with its type, sizes in range, the tile
/// inside the image; Error(path, what) otherwise.
TileInfo read_tile_info(const std::string& path);

/// Assembles tile PNGs (each with its sidecar; a sidecar's path names its PNG too) into the
/// whole image. Refuses, naming the file and the problem, a PNG whose size is not its tile's,
/// tiles of another scene, settings or frame than the first, tiles that overlap and, naming
/// `where` (the output), pixels no tile covers. Nothing is written here.
Image8 stitch_tiles(const std::vector<std::string>& files, const std::string& where);

}  // namespace clrt
