#pragma once
/// The build quality levels of a BLAS (docs/build-quality.md), shared by the scene file (a
/// per-mesh "quality" key), the builders and the commands' --quality option; their names are
/// clrt's vocabulary (include/clrt/names.h).
#include <clrt/names.h>
