#pragma once
/// Renders split into tiles and assembled again (public, include/clrt/files.h): what a tile
/// render records beside its PNG (`<png>.tile.json`), and the stitching that checks the tiles
/// belong together and cover the image exactly once before writing it.
#include <clrt/files.h>

#include "render.h"
