#include "tlas.h"

#include <algorithm>
#include <cmath>
#include <numeric>

#include "core/error.h"
#include "core/timer.h"

namespace clrt {

TlasBuilder parse_tlas_builder(const std::string& name) {
  if (name == "sah") return TlasBuilder::binned_sah;
  if (name == "ploc") return TlasBuilder::ploc;
  throw Error("--tlas", "unknown TLAS builder '" + name + "' (use sah or ploc)");
}

const char* tlas_builder_name(TlasBuilder b) { return b == TlasBuilder::ploc ? "ploc" : "sah"; }

namespace {

/// 30-bit Morton code of a point normalised to [0, 1]^3.
uint32_t morton(Vec3 p) {
  auto spread = [](uint32_t v) {
    v = (v * 0x00010001u) & 0xFF0000FFu;
    v = (v * 0x00000101u) & 0x0F00F00Fu;
    v = (v * 0x00000011u) & 0xC30C30C3u;
    v = (v * 0x00000005u) & 0x49249249u;
    return v;
  };
  auto q = [](float x) { return uint32_t(std::min(1023.0f, std::max(0.0f, x * 1024.0f))); };
  return (spread(q(p.x)) << 2) | (spread(q(p.y)) << 1) | spread(q(p.z));
}

struct Cluster {
  Aabb box;
  int32_t node;  ///< index into the temporary tree
};

struct TmpNode {
  Aabb box;
  int32_t left = -1, right = -1;
  uint32_t prim = 0;
};

}  // namespace

BuiltTree build_ploc(const std::vector<Aabb>& boxes, int radius) {
  BuiltTree out;
  std::vector<TmpNode> tmp;
  std::vector<Cluster> clusters;
  Aabb centers;
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Aabb& b = boxes[i];
    if (b.empty() || !finite(b.min) || !finite(b.max)) continue;
    centers.grow(b.center());
  }
  std::vector<std::pair<uint32_t, uint32_t>> keyed;
  Vec3 ext = centers.extent();
  for (size_t i = 0; i < boxes.size(); ++i) {
    const Aabb& b = boxes[i];
    if (b.empty() || !finite(b.min) || !finite(b.max)) continue;
    Vec3 c = b.center() - centers.min;
    Vec3 p{ext.x > 0 ? c.x / ext.x : 0, ext.y > 0 ? c.y / ext.y : 0, ext.z > 0 ? c.z / ext.z : 0};
    keyed.push_back({morton(p), uint32_t(i)});
  }
  if (keyed.empty()) return out;
  std::sort(keyed.begin(), keyed.end());
  tmp.reserve(keyed.size() * 2);
  for (auto& [code, prim] : keyed) {
    TmpNode t;
    t.box = boxes[prim];
    t.prim = prim;
    clusters.push_back({t.box, int32_t(tmp.size())});
    tmp.push_back(t);
  }
  std::vector<int32_t> nearest;
  std::vector<Cluster> next;
  while (clusters.size() > 1) {
    const int32_t n = int32_t(clusters.size());
    nearest.assign(size_t(n), -1);
    for (int32_t i = 0; i < n; ++i) {
      float best = INFINITY;
      int32_t lo = std::max(0, i - radius), hi = std::min(n - 1, i + radius);
      for (int32_t j = lo; j <= hi; ++j) {
        if (j == i) continue;
        Aabb u = clusters[size_t(i)].box;
        u.grow(clusters[size_t(j)].box);
        float a = u.half_area();
        if (a < best || (a == best && j < nearest[size_t(i)])) best = a, nearest[size_t(i)] = j;
      }
    }
    next.clear();
    for (int32_t i = 0; i < n; ++i) {
      int32_t j = nearest[size_t(i)];
      bool mutual = nearest[size_t(j)] == i;
      if (mutual && j < i) continue;  // merged when its partner came by
      if (mutual) {
        TmpNode t;
        t.box = clusters[size_t(i)].box;
        t.box.grow(clusters[size_t(j)].box);
        t.left = clusters[size_t(i)].node;
        t.right = clusters[size_t(j)].node;
        next.push_back({t.box, int32_t(tmp.size())});
        tmp.push_back(t);
      } else {
        next.push_back(clusters[size_t(i)]);
      }
    }
    if (next.size() == clusters.size()) {
      // Exact ties can leave no mutual pair; merge the first two so the loop always shrinks.
      TmpNode t;
      t.box = next[0].box;
      t.box.grow(next[1].box);
      t.left = next[0].node;
      t.right = next[1].node;
      next[0] = {t.box, int32_t(tmp.size())};
      tmp.push_back(t);
      next.erase(next.begin() + 1);
    }
    clusters.swap(next);
  }
  // Breadth-first relabelling into the flat layout: children of each inner node in a pair.
  std::vector<int32_t> queue{clusters[0].node};
  out.nodes.push_back(RtNode{});
  for (size_t k = 0; k < queue.size(); ++k) {
    const TmpNode& t = tmp[size_t(queue[k])];
    RtNode& n = out.nodes[k];
    set_node_box(n, t.box);
    if (t.left < 0) {
      n.left_first = uint32_t(out.order.size());
      n.count = 1;
      out.order.push_back(t.prim);
    } else {
      n.left_first = uint32_t(out.nodes.size());
      n.count = 0;
      queue.push_back(t.left);
      queue.push_back(t.right);
      out.nodes.push_back(RtNode{});
      out.nodes.push_back(RtNode{});
    }
  }
  return out;
}

Tlas build_tlas(const std::vector<Aabb>& boxes, TlasBuilder builder) {
  Timer timer;
  BuiltTree tree;
  if (builder == TlasBuilder::ploc) tree = build_ploc(boxes);
  if (builder != TlasBuilder::ploc || tree_stats(tree.nodes).depth > RT_MAX_DEPTH) {
    // The binned builder is depth-limited; clustering is not, so it falls back here.
    BuildOptions options;
    options.max_leaf = 2;
    tree = build_binned_sah(boxes, options);
  }
  Tlas tlas;
  tlas.nodes = std::move(tree.nodes);
  tlas.order = std::move(tree.order);
  tlas.stats = tree_stats(tlas.nodes);
  tlas.stats.build_ms = timer.ms();
  return tlas;
}

}  // namespace clrt
