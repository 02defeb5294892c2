#include "build_quality.h"

#include "error.h"

namespace clrt {

const char* quality_name(BuildQuality q) {
  return q == BuildQuality::fast ? "fast" : q == BuildQuality::high ? "high" : "medium";
}

BuildQuality parse_quality(const std::string& name, const std::string& where) {
  for (BuildQuality q : {BuildQuality::fast, BuildQuality::medium, BuildQuality::high})
    if (name == quality_name(q)) return q;
  throw Error(where, "unknown build quality '" + name + "' (fast, medium or high)");
}

}  // namespace clrt
