#include <cstdio>

#include "app.h"
#include "core/file_util.h"
#include "core/timer.h"
#include "render/tiles.h"

namespace clrt {

void add_stitch(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("stitch", "assemble the tile PNGs of clrt render --tile into the whole image");
  auto out = std::make_shared<std::string>();
  auto tiles = std::make_shared<std::vector<std::string>>();
  cmd->add_option("-o,--output", *out, "output PNG")->required();
  cmd->add_option("tiles", *tiles, "tile PNGs (each with its PNG.tile.json), or their .tile.json files")
      ->required();
  cmd->callback([=] {
    check_writable(*out);
    Timer t;
    Image8 image = stitch_tiles(*tiles, *out);
    write_png(image, *out);
    std::printf("stitched %zu tiles into %dx%d in %.1f ms\nwrote %s\n", tiles->size(), image.width,
                image.height, t.ms(), out->c_str());
  });
}

}  // namespace clrt
