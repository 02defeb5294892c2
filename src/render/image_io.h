#pragma once
/// Image files chosen by extension (write_image, image_format: public, include/clrt/files.h):
/// PNG, JPEG, BMP and TGA hold the 8-bit sRGB encoding of a render (to_srgb8), Radiance HDR its
/// linear, unclamped values. Encoded in memory with stb_image_write, then written atomically
/// (write_file_atomic), so a failed write leaves no half a file.
#include <clrt/files.h>

#include "render.h"
