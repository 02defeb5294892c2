#include "cluster_builder.h"

#include <algorithm>

#include "core/error.h"
#include "morton.h"

namespace clrt {

namespace {

/// The clusters of the sorted keys, as the start of each (in order) and a final end: ranges
/// of at most `most` keys split at their highest differing code bit.
std::vector<uint32_t> morton_cells(const std::vector<uint64_t>& keys, uint32_t most) {
  std::vector<uint32_t> starts;
  starts.reserve(keys.size() / std::max(1u, most / 2) + 2);
  struct Range {
    uint32_t begin, end;
  };
  std::vector<Range> todo{{0, uint32_t(keys.size())}};
  while (!todo.empty()) {
    Range r = todo.back();
    todo.pop_back();
    if (r.end - r.begin <= most) {
      starts.push_back(r.begin);
      continue;
    }
    const uint32_t diff = uint32_t(keys[r.begin] >> 32 ^ keys[r.end - 1] >> 32);
    uint32_t mid = r.begin + (r.end - r.begin) / 2;
    if (diff) {
      const int bit = 31 - __builtin_clz(diff);
      mid = uint32_t(std::partition_point(keys.begin() + r.begin, keys.begin() + r.end,
                                          [&](uint64_t k) { return !(k >> (32 + bit) & 1); }) -
                     keys.begin());
    }
    todo.push_back({mid, r.end});  // the left half comes out first: starts stay in order
    todo.push_back({r.begin, mid});
  }
  starts.push_back(uint32_t(keys.size()));
  return starts;
}

}  // namespace

BuiltTree build_clustered_sah(size_t count, const std::function<Aabb(size_t)>& box_of, const BuildOptions& options,
                              uint32_t cluster_size) {
  if (cluster_size < 1) throw Error("BVH build", "clusters need at least one primitive");
  BuiltTree out;
  std::vector<Aabb> boxes;
  reserve_huge(boxes, count);
  boxes.resize(count);
  parallel_ranges(count, options.threads, [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) boxes[i] = box_of(i);
  });
  const std::vector<uint64_t> keys = morton_sorted(boxes, options.threads);
  if (keys.empty()) return out;
  const std::vector<uint32_t> starts = morton_cells(keys, cluster_size);
  const size_t clusters = starts.size() - 1;
  std::vector<Aabb> cluster_box(clusters);
  parallel_ranges(clusters, options.threads, [&](size_t begin, size_t end) {
    for (size_t c = begin; c < end; ++c)
      for (uint32_t k = starts[c]; k < starts[c + 1]; ++k) cluster_box[c].grow(boxes[uint32_t(keys[k])]);
  });
  BuildOptions o = options;
  o.min_leaf = o.max_leaf = 1;
  BuiltTree tree = build_binned_sah(cluster_box, o);
  // Unions of valid boxes are valid: every cluster is in the tree.
  if (tree.order.size() != clusters) throw Error("BVH build", "a cluster's box was left out of the tree");
  // Slot s of the cluster tree holds cluster tree.order[s]; its primitives start at slot[s].
  std::vector<uint32_t> slot(clusters + 1, 0);
  for (size_t s = 0; s < clusters; ++s) {
    const uint32_t c = tree.order[s];
    slot[s + 1] = slot[s] + starts[c + 1] - starts[c];
  }
  out.nodes = std::move(tree.nodes);
  reserve_huge(out.order, keys.size());
  out.order.resize(keys.size());
  parallel_ranges(clusters, options.threads, [&](size_t begin, size_t end) {
    for (size_t s = begin; s < end; ++s) {
      const uint32_t c = tree.order[s];
      uint32_t k = slot[s];
      for (uint32_t i = starts[c]; i < starts[c + 1]; ++i) out.order[k++] = uint32_t(keys[i]);
    }
  });
  for (RtNode& n : out.nodes)
    if (n.count > 0) {
      const uint32_t first = slot[n.left_first];
      n.count = slot[n.left_first + n.count] - first;
      n.left_first = first;
    }
  return out;
}

}  // namespace clrt
