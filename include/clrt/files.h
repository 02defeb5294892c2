#pragma once
/// The files clrt writes besides scenes and ray files: images chosen by extension, the tiles
/// of a split render and their stitching, numbered frame files, and the atomic writes every
/// output goes through (a failed write leaves the old file or none, never half of one).
///
///   clrt::Image image{640, 360, std::vector<float>(3 * 640 * 360)};
///   device.render(scene, options, image.rgb.data());
///   clrt::write_image(image, "out.png");                        // or .jpg .bmp .tga .hdr
///
/// Part of the public API (include/clrt/); the library's own code uses these definitions.
#include <cstdint>
#include <string>
#include <vector>

#include "types.h"

namespace clrt {

/// Linear RGB image, 3 floats per pixel, row-major, y down (what Device::render writes).
struct Image {
  int width = 0, height = 0;
  std::vector<float> rgb;
};

/// 8-bit sRGB pixels, RGB, row-major, y down: what a PNG of clrt render holds.
struct Image8 {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};

/// The 8-bit sRGB encoding of an image (what write_image stores in a PNG).
Image8 to_srgb8(const Image& image);

/// The formats write_image writes.
enum class ImageFormat { png, jpeg, bmp, tga, hdr };

/// What a writer takes besides the pixels.
struct ImageWriteOptions {
  int jpeg_quality = 90;  ///< JPEG only: 1 (smallest) to 100 (best)
};

/// The format of `path` by its extension, ignoring case: .png, .jpg or .jpeg, .bmp, .tga, .hdr.
/// Throws Error(path, ...) for another extension or none. Looks at the name only, so a frame
/// pattern such as out/frame_%03d.png can be checked before any frame is rendered.
ImageFormat image_format(const std::string& path);
/// "PNG", "JPEG", "BMP", "TGA" or "Radiance HDR".
const char* image_format_name(ImageFormat format);
/// Writes the image in the format of path's extension, atomically: the 8-bit sRGB encoding for
/// PNG, JPEG, BMP and TGA, the linear floats for HDR. Error(path, what) when the extension is
/// unknown, the JPEG quality is outside 1..100, encoding fails or the file cannot be written.
void write_image(const Image& image, const std::string& path, const ImageWriteOptions& options = {});
/// The same for pixels already encoded as 8-bit sRGB; refuses .hdr, whose linear values they
/// no longer hold.
void write_image(const Image8& image, const std::string& path, const ImageWriteOptions& options = {});

/// Writes data to path through a temporary file in the same directory and a rename: the path
/// then holds its old contents or all of the new. A symbolic link is followed (its target is
/// written, the link stays). Anything but a regular file (a directory, a device such as
/// /dev/null, a FIFO) is refused before anything is written. Error(path, "cannot write: ...").
void write_file_atomic(const std::string& path, const std::string& data);
/// The same for size bytes at data.
void write_file_atomic(const std::string& path, const void* data, size_t size);
/// The checks write_file_atomic makes before writing, for a command to run before its work so
/// that a bad output path fails at once: Error(path, "cannot write: ...") for what it refuses
/// or a directory that does not exist. Returns the file that would be replaced (path, or a
/// link's resolved target). Uses stat only.
std::string check_writable(const std::string& path);

/// Checks a printf pattern for numbered files (out/frame_%04d.png): exactly one integer
/// conversion, %% for a literal percent sign, nothing else. Error(where, ...) otherwise.
void check_frame_pattern(const std::string& pattern, const std::string& where);
/// The pattern (checked by check_frame_pattern) with `frame` in it.
std::string frame_path(const std::string& pattern, int frame);

/// Why `tile` is not a non-empty rectangle inside a width x height image, or "" when it is.
std::string tile_problem(const PixelRect& tile, int width, int height);

/// The sidecar of a tile PNG (`<png>.tile.json`): everything that decides its pixels, and
/// where it goes in the whole image.
struct TileInfo {
  std::string scene;                              ///< scene path as given (for messages; not compared)
  std::string scene_hash;                         ///< Scene::hash() of the scene as loaded (compared)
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

/// x with `digits` significant digits in fixed notation, without an exponent: 14.48 -> "14.5",
/// 5.812 -> "5.81", 0.003312 -> "0.00331", 1234.6 -> "1235" (whole numbers keep every digit).
/// Zero is "0"; infinities and NaN print as "inf", "-inf", "nan". How clrt prints rates.
std::string format_significant(double x, int digits = 3);

}  // namespace clrt
