#include "sah_builder.h"

#include <algorithm>
#include <cmath>

#include "core/error.h"

namespace clrt {

namespace {

struct Bin {
  Aabb box;
  uint32_t count = 0;
};

struct Task {
  uint32_t node, begin, end;
  int depth;
};

bool box_ok(const Aabb& b) { return !b.empty() && finite(b.min) && finite(b.max); }

}  // namespace

BuiltTree build_binned_sah(const std::vector<Aabb>& boxes, const BuildOptions& options) {
  BuiltTree tree;
  std::vector<Vec3> centroid(boxes.size());
  tree.order.reserve(boxes.size());
  for (size_t i = 0; i < boxes.size(); ++i) {
    if (!box_ok(boxes[i])) continue;
    tree.order.push_back(uint32_t(i));
    centroid[i] = boxes[i].center();
  }
  const uint32_t n = uint32_t(tree.order.size());
  if (n == 0) return tree;
  if (size_t(n) * 2 >= size_t(RT_INVALID) - 2) throw Error("BVH build", "too many primitives");
  tree.nodes.reserve(size_t(n) * 2);
  tree.nodes.push_back(RtNode{});
  const int nb = std::max(2, options.bins);
  std::vector<Bin> bins(size_t(3 * nb));
  std::vector<float> right_area(static_cast<size_t>(nb));
  std::vector<uint32_t> right_count(static_cast<size_t>(nb));
  std::vector<Task> stack{{0, 0, n, 1}};
  while (!stack.empty()) {
    Task task = stack.back();
    stack.pop_back();
    Aabb box, cbox;
    for (uint32_t i = task.begin; i < task.end; ++i) {
      box.grow(boxes[tree.order[i]]);
      cbox.grow(centroid[tree.order[i]]);
    }
    RtNode& node = tree.nodes[task.node];
    set_node_box(node, box);
    const uint32_t count = task.end - task.begin;
    node.left_first = task.begin;
    node.count = count;
    if (count <= 1 || task.depth >= options.max_depth) continue;

    // Bin centroids along all three axes in one pass.
    Vec3 ext = cbox.extent();
    float scale[3];
    for (int a = 0; a < 3; ++a) scale[a] = ext[a] > 0 ? float(nb) / ext[a] : 0.0f;
    for (Bin& b : bins) b = Bin{};
    for (uint32_t i = task.begin; i < task.end; ++i) {
      uint32_t p = tree.order[i];
      for (int a = 0; a < 3; ++a) {
        if (scale[a] == 0) continue;
        int k = std::min(nb - 1, int((centroid[p][a] - cbox.min[a]) * scale[a]));
        Bin& b = bins[size_t(a * nb + k)];
        b.box.grow(boxes[p]);
        b.count++;
      }
    }
    float best_cost = INFINITY;
    int best_axis = -1, best_split = 0;
    for (int a = 0; a < 3; ++a) {
      if (scale[a] == 0) continue;
      Aabb acc;
      uint32_t acc_n = 0;
      for (int k = nb - 1; k > 0; --k) {
        acc.grow(bins[size_t(a * nb + k)].box);
        acc_n += bins[size_t(a * nb + k)].count;
        right_area[size_t(k)] = acc.half_area();
        right_count[size_t(k)] = acc_n;
      }
      acc = Aabb{};
      acc_n = 0;
      for (int k = 0; k < nb - 1; ++k) {
        acc.grow(bins[size_t(a * nb + k)].box);
        acc_n += bins[size_t(a * nb + k)].count;
        if (acc_n == 0 || right_count[size_t(k + 1)] == 0) continue;
        float cost = acc.half_area() * float(acc_n) + right_area[size_t(k + 1)] * float(right_count[size_t(k + 1)]);
        if (cost < best_cost) best_cost = cost, best_axis = a, best_split = k + 1;
      }
    }
    if (best_axis < 0) {
      // All centroids coincide: no SAH split exists. Above max_leaf, split at the middle of
      // the range (object median) so leaves stay small while the depth bound allows.
      if (count <= uint32_t(options.max_leaf)) continue;
      uint32_t mid = task.begin + count / 2;
      uint32_t left = uint32_t(tree.nodes.size());
      tree.nodes[task.node].left_first = left;
      tree.nodes[task.node].count = 0;
      tree.nodes.push_back(RtNode{});
      tree.nodes.push_back(RtNode{});
      stack.push_back({left + 1, mid, task.end, task.depth + 1});
      stack.push_back({left, task.begin, mid, task.depth + 1});
      continue;
    }
    float area = box.half_area();
    float leaf_cost = kIntersectCost * float(count) * area;
    float split_cost = kTraversalCost * area + kIntersectCost * best_cost;
    if (split_cost >= leaf_cost && count <= uint32_t(options.max_leaf)) continue;

    const float cmin = cbox.min[best_axis], s = scale[best_axis];
    auto mid_it = std::partition(tree.order.begin() + task.begin, tree.order.begin() + task.end,
                                 [&](uint32_t p) {
                                   int k = std::min(nb - 1, int((centroid[p][best_axis] - cmin) * s));
                                   return k < best_split;
                                 });
    uint32_t mid = uint32_t(mid_it - tree.order.begin());
    if (mid == task.begin || mid == task.end) continue;
    uint32_t left = uint32_t(tree.nodes.size());
    tree.nodes[task.node].left_first = left;
    tree.nodes[task.node].count = 0;
    tree.nodes.push_back(RtNode{});
    tree.nodes.push_back(RtNode{});
    stack.push_back({left + 1, mid, task.end, task.depth + 1});
    stack.push_back({left, task.begin, mid, task.depth + 1});
  }
  return tree;
}

BuildStats tree_stats(const std::vector<RtNode>& nodes) {
  BuildStats s;
  if (nodes.empty()) return s;
  s.nodes = nodes.size();
  double root_area = node_box(nodes[0]).half_area();
  std::vector<std::pair<uint32_t, int>> stack{{0, 1}};
  double cost = 0;
  while (!stack.empty()) {
    auto [i, d] = stack.back();
    stack.pop_back();
    const RtNode& n = nodes[i];
    s.depth = std::max(s.depth, d);
    double area = node_box(n).half_area();
    if (n.count > 0) {
      s.leaves++;
      s.max_leaf_size = std::max(s.max_leaf_size, size_t(n.count));
      cost += kIntersectCost * area * n.count;
    } else {
      cost += kTraversalCost * area;
      stack.push_back({n.left_first, d + 1});
      stack.push_back({n.left_first + 1, d + 1});
    }
  }
  s.sah_cost = root_area > 0 ? cost / root_area : cost;
  return s;
}

}  // namespace clrt
