#include "image_io.h"

#include <stb/stb_image_write.h>

#include <cctype>

#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

namespace {

const char* const kExtensions = ".png, .jpg, .jpeg, .bmp, .tga or .hdr";

/// The bytes an stb_image_write *_to_func writer produces, gathered in memory.
struct Sink {
  std::string data;
  static void append(void* context, void* data, int size) {
    static_cast<Sink*>(context)->data.append(static_cast<const char*>(data), size_t(size));
  }
};

/// Throws unless the encoder succeeded; writes what it produced atomically.
void finish(bool encoded, const Sink& sink, ImageFormat format, const std::string& path) {
  if (!encoded || sink.data.empty())
    throw Error(path, std::string(image_format_name(format)) + " encoding failed");
  write_file_atomic(path, sink.data);
}

}  // namespace

ImageFormat image_format(const std::string& path) {
  const size_t slash = path.find_last_of('/');
  const std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
  const size_t dot = name.find_last_of('.');
  // A leading dot names a hidden file (".png" is a name, not an extension), as std::filesystem has it.
  if (dot == std::string::npos || dot == 0)
    throw Error(path, std::string("no image extension; use ") + kExtensions);
  std::string ext = name.substr(dot);
  for (char& c : ext) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ext == ".png") return ImageFormat::png;
  if (ext == ".jpg" || ext == ".jpeg") return ImageFormat::jpeg;
  if (ext == ".bmp") return ImageFormat::bmp;
  if (ext == ".tga") return ImageFormat::tga;
  if (ext == ".hdr") return ImageFormat::hdr;
  throw Error(path, "unknown image extension '" + name.substr(dot) + "'; use " + kExtensions);
}

const char* image_format_name(ImageFormat format) {
  switch (format) {
    case ImageFormat::png:
      return "PNG";
    case ImageFormat::jpeg:
      return "JPEG";
    case ImageFormat::bmp:
      return "BMP";
    case ImageFormat::tga:
      return "TGA";
    case ImageFormat::hdr:
      return "Radiance HDR";
  }
  return "?";
}

void write_image(const Image& image, const std::string& path, const ImageWriteOptions& options) {
  if (image_format(path) != ImageFormat::hdr) return write_image(to_srgb8(image), path, options);
  Sink sink;
  finish(stbi_write_hdr_to_func(Sink::append, &sink, image.width, image.height, 3, image.rgb.data()) != 0,
         sink, ImageFormat::hdr, path);
}

void write_image(const Image8& image, const std::string& path, const ImageWriteOptions& options) {
  const ImageFormat format = image_format(path);
  const int w = image.width, h = image.height;
  const void* px = image.rgb.data();
  Sink sink;
  bool encoded = false;
  switch (format) {
    case ImageFormat::png:
      return write_png(image, path);
    case ImageFormat::jpeg:
      if (options.jpeg_quality < 1 || options.jpeg_quality > 100)
        throw Error(path, "JPEG quality " + std::to_string(options.jpeg_quality) + " is not in 1..100");
      encoded = stbi_write_jpg_to_func(Sink::append, &sink, w, h, 3, px, options.jpeg_quality) != 0;
      break;
    case ImageFormat::bmp:
      encoded = stbi_write_bmp_to_func(Sink::append, &sink, w, h, 3, px) != 0;
      break;
    case ImageFormat::tga:
      encoded = stbi_write_tga_to_func(Sink::append, &sink, w, h, 3, px) != 0;
      break;
    case ImageFormat::hdr:
      throw Error(path, "a Radiance HDR file holds linear values, and these pixels are 8-bit sRGB already");
  }
  finish(encoded, sink, format, path);
}

}  // namespace clrt
