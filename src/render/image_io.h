#pragma once
/// Image files chosen by extension: PNG, JPEG, BMP and TGA hold the 8-bit sRGB encoding of a
/// render (to_srgb8), Radiance HDR its linear, unclamped values. Encoded in memory with
/// stb_image_write, then written atomically (write_file_atomic), so a failed write leaves no
/// half a file.
#include <string>

#include "render.h"

namespace clrt {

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

/// Writes the image in the format of path's extension: the 8-bit sRGB encoding for PNG (as
/// write_png), JPEG, BMP and TGA, the linear floats for HDR. Error(path, what) when the
/// extension is unknown, the JPEG quality is outside 1..100, encoding fails or the file cannot
/// be written.
void write_image(const Image& image, const std::string& path, const ImageWriteOptions& options = {});
/// The same for pixels already encoded as 8-bit sRGB; refuses .hdr, whose linear values they
/// no longer hold.
void write_image(const Image8& image, const std::string& path, const ImageWriteOptions& options = {});

}  // namespace clrt
