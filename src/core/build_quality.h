#pragma once
/// The build quality levels of a BLAS (docs/build-quality.md), shared by the scene file
/// (a per-mesh "quality" key), the builders and the commands' --quality option.
#include <string>

#include <clrt/types.h>

namespace clrt {


/// "fast", "medium", "high".
const char* quality_name(BuildQuality q);
/// Parses a quality name; throws Error(where, ...) naming the accepted ones.
BuildQuality parse_quality(const std::string& name, const std::string& where);

}  // namespace clrt
