#pragma once
/// Top-level acceleration structure over instance world boxes, rebuilt whenever instances move.
#include <string>
#include <vector>

#include "sah_builder.h"

namespace clrt {

enum class TlasBuilder {
  binned_sah,  ///< the shared top-down binned SAH builder
  ploc,        ///< agglomerative clustering (series part 6, Walter et al. 2008) made fast by
               ///< locally ordered clustering over Morton order (Meister & Bittner, PLOC, 2018)
};

TlasBuilder parse_tlas_builder(const std::string& name);
const char* tlas_builder_name(TlasBuilder b);

/// Flat TLAS: nodes rooted at 0; leaves refer to ranges of order (instance indices).
/// Empty when there are no (non-empty) instances.
struct Tlas {
  std::vector<RtNode> nodes;
  std::vector<uint32_t> order;
  BuildStats stats;
};

/// Builds a TLAS over instance world boxes (empty boxes are left out).
Tlas build_tlas(const std::vector<Aabb>& boxes, TlasBuilder builder);

/// PLOC clustering; search radius is the number of neighbours examined on each side in
/// Morton order.
BuiltTree build_ploc(const std::vector<Aabb>& boxes, int radius = 16);

}  // namespace clrt
