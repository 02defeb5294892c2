#include "tiles.h"

#include <algorithm>
#include <cstring>
#include <nlohmann/json.hpp>
#include <utility>

#include "core/error.h"
#include "core/file_util.h"
#include "scene/json_parse.h"

namespace clrt {

namespace {

using nlohmann::json;

const char* const kSuffix = ".tile.json";

std::string size_text(int w, int h) { return std::to_string(w) + "x" + std::to_string(h); }

std::string rect_text(const PixelRect& r) {
  return size_text(r.width, r.height) + " at (" + std::to_string(r.x) + ", " + std::to_string(r.y) + ")";
}

/// The values that must agree between the tiles of one image, by name.
std::vector<std::pair<const char*, std::string>> compared(const TileInfo& t) {
  return {{"scene hash", t.scene_hash},
          {"width", std::to_string(t.width)},
          {"height", std::to_string(t.height)},
          {"spp", std::to_string(t.spp)},
          {"seed", std::to_string(t.seed)},
          {"depth", std::to_string(t.depth)},
          {"layout", t.layout},
          {"tlas", t.tlas},
          {"frame", std::to_string(t.frame)}};
}

bool overlap(const PixelRect& a, const PixelRect& b) {
  return a.x < b.x + b.width && b.x < a.x + a.width && a.y < b.y + b.height && b.y < a.y + a.height;
}

}  // namespace

std::string tile_sidecar_path(const std::string& png) { return png + kSuffix; }

std::string tile_info_json(const TileInfo& t) {
  json j = {{"scene", t.scene},   {"scene_hash", t.scene_hash},
            {"device", t.device}, {"width", t.width},
            {"height", t.height}, {"spp", t.spp},
            {"seed", t.seed},     {"depth", t.depth},
            {"layout", t.layout}, {"tlas", t.tlas},
            {"frame", t.frame},   {"tile", {t.tile.x, t.tile.y, t.tile.width, t.tile.height}}};
  return j.dump(1) + "\n";
}

TileInfo read_tile_info(const std::string& path) {
  json j = parse_json(read_file(path, size_t(1) << 20, Pipes::accepted, "a tile sidecar"), path);
  if (!j.is_object()) throw Error(path, "is not a JSON object");
  const char* keys[] = {"scene", "scene_hash", "device", "width", "height", "spp",
                        "seed",  "depth",      "layout", "tlas",  "frame",  "tile"};
  for (const auto& item : j.items())
    if (std::find_if(std::begin(keys), std::end(keys), [&](const char* k) { return item.key() == k; }) ==
        std::end(keys))
      throw Error(path, "unknown key '" + item.key() + "'");
  auto at = [&](const char* key) -> const json& {
    if (!j.contains(key)) throw Error(path, std::string("missing key '") + key + "'");
    return j[key];
  };
  auto text = [&](const char* key) {
    if (!at(key).is_string()) throw Error(path, std::string(key) + ": not a string");
    return at(key).get<std::string>();
  };
  auto number = [&](const json& v, const std::string& key, int64_t lo, int64_t hi) {
    if (!v.is_number_integer() || v.get<int64_t>() < lo || v.get<int64_t>() > hi)
      throw Error(path, key + ": not an integer in " + std::to_string(lo) + ".." + std::to_string(hi));
    return v.get<int64_t>();
  };
  TileInfo t;
  t.scene = text("scene"), t.scene_hash = text("scene_hash"), t.device = text("device");
  t.layout = text("layout"), t.tlas = text("tlas");
  t.width = int(number(at("width"), "width", 1, 16384));
  t.height = int(number(at("height"), "height", 1, 16384));
  t.spp = int(number(at("spp"), "spp", 1, 4096));
  t.seed = uint32_t(number(at("seed"), "seed", 0, UINT32_MAX));
  t.depth = int(number(at("depth"), "depth", 0, 16));
  t.frame = int(number(at("frame"), "frame", 0, 100000));
  const json& r = at("tile");
  if (!r.is_array() || r.size() != 4) throw Error(path, "tile: not an array [x, y, width, height]");
  int v[4];
  for (int i = 0; i < 4; ++i) v[i] = int(number(r[size_t(i)], "tile[" + std::to_string(i) + "]", 0, 16384));
  t.tile = {v[0], v[1], v[2], v[3]};
  std::string problem = tile_problem(t.tile, t.width, t.height);
  if (!problem.empty()) throw Error(path, "tile: " + problem);
  return t;
}

Image8 stitch_tiles(const std::vector<std::string>& files, const std::string& where) {
  if (files.empty()) throw Error(where, "no tiles to stitch");
  std::vector<std::string> pngs;
  std::vector<TileInfo> infos;
  uint64_t area = 0;
  for (const std::string& f : files) {
    std::string png = ends_with(f, kSuffix) ? f.substr(0, f.size() - std::strlen(kSuffix)) : f;
    TileInfo t = read_tile_info(tile_sidecar_path(png));
    if (!infos.empty()) {
      const TileInfo& first = infos[0];
      auto a = compared(first), b = compared(t);
      for (size_t k = 0; k < a.size(); ++k)
        if (a[k].second != b[k].second)
          throw Error(png, std::string(a[k].first) + " " + b[k].second +
                               (k == 0 ? " (scene " + t.scene + ")" : "") + ", but " + pngs[0] + " has " +
                               a[k].second + (k == 0 ? " (scene " + first.scene + ")" : "") +
                               ": the tiles of one image share scene, settings and frame");
    }
    for (size_t i = 0; i < infos.size(); ++i)
      if (overlap(infos[i].tile, t.tile))
        throw Error(png, "its tile " + rect_text(t.tile) + " overlaps the tile " + rect_text(infos[i].tile) +
                             " of " + pngs[i]);
    area += t.tile.pixel_count();
    pngs.push_back(png);
    infos.push_back(std::move(t));
  }
  const int width = infos[0].width, height = infos[0].height;
  if (area != uint64_t(width) * uint64_t(height)) {
    // No overlaps and every tile inside: the missing area is a gap; find its first pixel.
    std::vector<uint8_t> covered(size_t(width) * size_t(height), 0);
    for (const TileInfo& t : infos)
      for (int y = t.tile.y; y < t.tile.y + t.tile.height; ++y)
        std::memset(&covered[size_t(y) * size_t(width) + size_t(t.tile.x)], 1, size_t(t.tile.width));
    size_t first = size_t(std::find(covered.begin(), covered.end(), uint8_t(0)) - covered.begin());
    throw Error(where, std::to_string(uint64_t(width) * uint64_t(height) - area) + " pixels of the " +
                           size_text(width, height) + " image are in no tile, the first at (" +
                           std::to_string(first % size_t(width)) + ", " +
                           std::to_string(first / size_t(width)) + ")");
  }
  Image8 out{width, height, std::vector<uint8_t>(size_t(width) * size_t(height) * 3)};
  for (size_t i = 0; i < pngs.size(); ++i) {
    const PixelRect& r = infos[i].tile;
    Image8 tile = read_png(pngs[i]);
    if (tile.width != r.width || tile.height != r.height)
      throw Error(pngs[i], "the image is " + size_text(tile.width, tile.height) +
                               ", but its sidecar's tile is " + size_text(r.width, r.height));
    for (int y = 0; y < r.height; ++y)
      std::memcpy(&out.rgb[3 * ((size_t(r.y) + size_t(y)) * size_t(width) + size_t(r.x))],
                  &tile.rgb[3 * size_t(y) * size_t(r.width)], 3 * size_t(r.width));
  }
  return out;
}

}  // namespace clrt
