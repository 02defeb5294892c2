#pragma once
/// The build quality levels of a BLAS (README "Build quality"), shared by the scene file
/// (a per-mesh "quality" key), the builders and the commands' --quality option.
#include <string>

namespace clrt {

/// How much work a BLAS build spends on its tree: fast (the binned SAH with fewer bins and
/// larger leaves), medium (the binned SAH), high (spatial splits, then reinsertion).
enum class BuildQuality { fast, medium, high };

/// "fast", "medium", "high".
const char* quality_name(BuildQuality q);
/// Parses a quality name; throws Error(where, ...) naming the accepted ones.
BuildQuality parse_quality(const std::string& name, const std::string& where);

}  // namespace clrt
