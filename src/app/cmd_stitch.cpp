#include <cstdio>

#include "app.h"

namespace clrt {

void add_stitch(CLI::App& app) {
  auto* cmd =
      app.add_subcommand("stitch", "assemble the tile PNGs of clrt render --tile into the whole image");
  auto out = std::make_shared<std::string>();
  auto write_options = std::make_shared<ImageWriteOptions>();
  auto tiles = std::make_shared<std::vector<std::string>>();
  cmd->add_option("-o,--output", *out,
                  "output image, its format by extension: .png, .jpg/.jpeg, .bmp or .tga")
      ->required();
  cmd->add_option("--jpeg-quality", write_options->jpeg_quality, "quality of a .jpg/.jpeg output, 1-100")
      ->capture_default_str()
      ->check(CLI::Range(1, 100));
  cmd->add_option("tiles", *tiles, "tile PNGs (each with its PNG.tile.json), or their .tile.json files")
      ->required();
  cmd->callback([=] {
    check_writable(*out);
    // The tiles hold 8-bit sRGB: the linear values a .hdr file is for are gone.
    if (image_format(*out) == ImageFormat::hdr)
      throw Error(*out,
                  "clrt stitch assembles 8-bit PNG tiles and cannot write the linear values of .hdr; "
                  "render the whole image to .hdr, or stitch to .png, .jpg, .jpeg, .bmp or .tga");
    Timer t;
    Image8 image = stitch_tiles(*tiles, *out);
    write_image(image, *out, *write_options);
    std::printf("stitched %zu tiles into %dx%d in %.1f ms\nwrote %s\n", tiles->size(), image.width,
                image.height, t.ms(), out->c_str());
  });
}

}  // namespace clrt
