#include "wide.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>

#include "core/error.h"

namespace clrt {

namespace {

constexpr float kInf = std::numeric_limits<float>::infinity();

/// A binary subtree of at most this many triangles becomes one leaf (of at most two packets).
/// Measured (clrt bench, dragon 871k and armadillos, host and PoCL, medians of 5): merging up to
/// 4 / 8 / 12 / 16 triangles gave host camera rays 25.5-26.6 / 27.7-30.1 / 29.7 / 28.4 Mrays/s on
/// the dragon and shadow rays 6.15 / 7.2-7.5 / 7.0 / 6.6; 8 also fills packets best.
constexpr uint32_t kMergeTriangles = 2 * RT_PACKET;

}  // namespace

void order_lanes(RtWideNode& n) {
  // Eight doubles and eight 64-bit masks of GCC/Clang's vector extensions (the host side of
  // kernels/rt_simd.h): the keys of one octant in one register.
  static_assert(RT_WIDTH == 8, "one vector of keys per node");
  typedef double D8 __attribute__((vector_size(8 * sizeof(double))));
  typedef long long M8 __attribute__((vector_size(8 * sizeof(long long))));
  D8 cx, cy, cz;
  M8 used, index;
  for (int i = 0; i < RT_WIDTH; ++i) {
    cx[i] = double(n.min_x[i]) + double(n.max_x[i]);
    cy[i] = double(n.min_y[i]) + double(n.max_y[i]);
    cz[i] = double(n.min_z[i]) + double(n.max_z[i]);
    used[i] = n.child[i] == RT_INVALID ? 0 : -1;
    index[i] = i;
  }
  const D8 inf = D8{} + std::numeric_limits<double>::infinity();
  uint32_t rows[RT_WIDTH] = {};  // each rank's slots of the four octants, shifted into place
  for (int q = 0; q < 4; ++q) {
    const double sy = q & 1 ? -1.0 : 1.0, sz = q & 2 ? -1.0 : 1.0;
    const D8 k = cx + sy * cy + sz * cz;
    const D8 key = (used & (k == k)) ? k : inf;
    // A stable sort by rank: lane j goes after every lane of smaller key and every earlier
    // lane of equal key. Counting compares all pairs at once and leaves no data-dependent
    // branch (the insertion sort's branches were most of a TLAS collapse, perf).
    M8 rank = M8{};
    for (int i = 0; i < RT_WIDTH; ++i) rank -= (key[i] < key) | ((key[i] == key) & (i < index));
    for (int j = 0; j < RT_WIDTH; ++j) rows[rank[j]] |= uint32_t(j) << (RT_ORDER_SHIFT + 3u * uint32_t(q));
  }
  const uint32_t order_bits = 0xFFFu << RT_ORDER_SHIFT;
  for (int r = 0; r < RT_WIDTH; ++r) n.meta[r] = (n.meta[r] & ~order_bits) | rows[r];
}

namespace {

RtWideNode empty_wide_node() {
  RtWideNode n;
  for (int i = 0; i < RT_WIDTH; ++i) {
    n.min_x[i] = n.min_y[i] = n.min_z[i] = kInf;
    n.max_x[i] = n.max_y[i] = n.max_z[i] = -kInf;
    n.child[i] = RT_INVALID;
    n.meta[i] = uint32_t(i) * (1u | 1u << 3 | 1u << 6 | 1u << 9) << RT_ORDER_SHIFT;  // slot order
  }
  return n;
}

void set_lane_box(RtWideNode& n, int i, const RtNode& b) {
  n.min_x[i] = b.min_x, n.min_y[i] = b.min_y, n.min_z[i] = b.min_z;
  n.max_x[i] = b.max_x, n.max_y[i] = b.max_y, n.max_z[i] = b.max_z;
}

Aabb lane_box(const RtWideNode& n, int i) {
  Aabb b;
  b.min = {n.min_x[i], n.min_y[i], n.min_z[i]};
  b.max = {n.max_x[i], n.max_y[i], n.max_z[i]};
  return b;
}

/// The greedy choice of a wide node's lanes under inner binary node b: its two children, then
/// the inner lane of largest surface area opened until `width` lanes or none can be opened.
template <typename LeafLike>
void greedy_lanes(const BigVector<RtNode>& bin, int width, LeafLike leaf_like, uint32_t b,
                  std::vector<uint32_t>& lanes) {
  lanes.push_back(bin[b].left_first);
  lanes.push_back(bin[b].left_first + 1);
  while (int(lanes.size()) < width) {
    int best = -1;
    float best_area = -1;
    for (size_t i = 0; i < lanes.size(); ++i) {
      const RtNode& n = bin[lanes[i]];
      if (n.count > 0 || leaf_like(lanes[i])) continue;
      float a = node_box(n).half_area();
      if (a > best_area) best_area = a, best = int(i);
    }
    if (best < 0) break;
    uint32_t c = lanes[size_t(best)];
    lanes[size_t(best)] = bin[c].left_first;
    lanes.insert(lanes.begin() + best + 1, bin[c].left_first + 1);
  }
}

/// A wide node to fill (its index in the output) from the binary node below it.
struct Pending {
  uint32_t wide, binary;
};

/// Fills out[p.wide]'s lanes from binary node p.binary (greedy_lanes; the node itself when it
/// is one leaf, which happens only at the top of a tree that is one leaf). Each inner lane
/// gets a fresh empty node appended to out and to todo. leaf_like(b): binary node b becomes
/// one leaf; emit_leaf(b) returns its (first, count) in the output's units.
template <typename LeafLike, typename EmitLeaf>
void collapse_node(const BigVector<RtNode>& bin, int width, LeafLike& leaf_like, EmitLeaf& emit_leaf, Pending p,
                   BigVector<RtWideNode>& out, std::vector<Pending>& todo, std::vector<uint32_t>& lanes) {
  lanes.clear();
  const RtNode& root = bin[p.binary];
  if (root.count > 0 || leaf_like(p.binary)) {
    lanes.push_back(p.binary);
  } else {
    greedy_lanes(bin, width, leaf_like, p.binary, lanes);
  }
  for (size_t i = 0; i < lanes.size(); ++i) {
    uint32_t b = lanes[i];
    const RtNode& n = bin[b];
    set_lane_box(out[p.wide], int(i), n);
    if (n.count > 0 || leaf_like(b)) {
      std::pair<uint32_t, uint32_t> leaf = emit_leaf(b);
      if (leaf.second > RT_LEAF_MASK)
        throw Error("wide layout", "a leaf of " + std::to_string(leaf.second) + " primitives is more than " +
                                       std::to_string(RT_LEAF_MASK) + ", the most a wide node lane holds");
      out[p.wide].child[i] = leaf.first;
      out[p.wide].meta[i] = leaf.second;
    } else {
      uint32_t child = uint32_t(out.size());
      out[p.wide].child[i] = child;
      out[p.wide].meta[i] = 0;
      out.push_back(empty_wide_node());
      todo.push_back({child, b});
    }
  }
  order_lanes(out[p.wide]);
}

/// Takes no pending node away from collapse_subtree.
struct DivertNone {
  bool operator()(const Pending&) const { return false; }
};

/// The collapse of the binary subtree under root.binary into out, whose node root.wide
/// (existing) takes its root; nodes in depth-first order, children after their parents. A
/// pending node for which divert(p) is true is left to the caller (its wide node stays empty).
template <typename LeafLike, typename EmitLeaf, typename Divert = DivertNone>
void collapse_subtree(const BigVector<RtNode>& bin, int width, LeafLike leaf_like, EmitLeaf emit_leaf,
                      Pending root, BigVector<RtWideNode>& out, Divert divert = {}) {
  std::vector<Pending> todo{root};
  std::vector<uint32_t> lanes;
  while (!todo.empty()) {
    Pending p = todo.back();
    todo.pop_back();
    if (divert(p)) continue;
    collapse_node(bin, width, leaf_like, emit_leaf, p, out, todo, lanes);
  }
}

void check_width(int width) {
  if (width < 2 || width > RT_WIDTH) throw Error("wide layout", "width must be 2 to 8");
}

/// BLAS collapses of at least this many binary nodes run in parallel. (A TLAS of 10,000
/// instances, 16k binary nodes, collapsed in parts on two threads took 0.54-0.56 ms against
/// 0.53-0.72 ms serially: TLASes stay serial.)
constexpr size_t kParallelCollapse = 65536;

/// Writes the packets of wide leaves into an array sized beforehand, from slot `next` on.
struct PacketWriter {
  PacketWriter(const BigVector<RtNode>& b, const BigVector<RtTriangle>& t, RtTriPacket* p, uint32_t first)
      : bin(b), tris(t), packets(p), next(first) {}
  const BigVector<RtNode>& bin;
  const BigVector<RtTriangle>& tris;
  RtTriPacket* packets;
  uint32_t next;
  std::vector<uint32_t> slots, stack;

  /// Packs the triangles under binary node b (leaf order) into the next packets; returns
  /// the leaf's (first packet, packet count).
  std::pair<uint32_t, uint32_t> operator()(uint32_t b) {
    slots.clear();
    stack.assign(1, b);
    while (!stack.empty()) {
      const RtNode& n = bin[stack.back()];
      stack.pop_back();
      if (n.count > 0) {
        for (uint32_t k = 0; k < n.count; ++k) slots.push_back(n.left_first + k);
      } else {
        stack.push_back(n.left_first + 1);
        stack.push_back(n.left_first);
      }
    }
    const uint32_t first = next;
    for (size_t k = 0; k < slots.size(); k += RT_PACKET) {
      RtTriPacket p{};
      for (int l = 0; l < RT_PACKET; ++l) {
        p.prim_id[l] = p.tri_index[l] = RT_INVALID;  // unused lanes: ids invalid, vertices 0
        if (k + size_t(l) >= slots.size()) continue;
        const RtTriangle& tri = tris[slots[k + size_t(l)]];
        p.v0[0][l] = tri.v0_x, p.v0[1][l] = tri.v0_y, p.v0[2][l] = tri.v0_z;
        p.v1[0][l] = tri.v1_x, p.v1[1][l] = tri.v1_y, p.v1[2][l] = tri.v1_z;
        p.v2[0][l] = tri.v2_x, p.v2[1][l] = tri.v2_y, p.v2[2][l] = tri.v2_z;
        p.prim_id[l] = tri.prim_id;
        p.tri_index[l] = slots[k + size_t(l)];
      }
      packets[next++] = p;
    }
    return {first, next - first};
  }
};

}  // namespace

WideTree collapse_blas(const BigVector<RtNode>& bin, const BigVector<RtTriangle>& tris, int width, int threads) {
  WideTree t;
  check_width(width);
  if (bin.empty()) return t;
  // Triangles under each binary node, and the packets its wide leaves will take (a leaf's
  // packets do not depend on the greedy choices above it); children follow their parents, so
  // one backward pass.
  std::vector<uint32_t> under(bin.size(), 0), packets_under(bin.size(), 0);
  for (size_t i = bin.size(); i-- > 0;) {
    const RtNode& n = bin[i];
    under[i] = n.count > 0 ? n.count : under[n.left_first] + under[n.left_first + 1];
    packets_under[i] = n.count > 0 || under[i] <= kMergeTriangles
                           ? (under[i] + RT_PACKET - 1) / RT_PACKET
                           : packets_under[n.left_first] + packets_under[n.left_first + 1];
  }
  auto leaf_like = [&](uint32_t b) { return under[b] <= kMergeTriangles; };
  reserve_huge(t.packets, packets_under[0]);
  t.packets.resize(packets_under[0]);
  // Subtrees of at most `grain` triangles are collapsed as tasks, each into its own node
  // array and its range of the packets, the wide nodes above them first; the tasks' nodes are
  // then appended in task order, so the result depends on the tree alone.
  const bool parallel = bin.size() >= kParallelCollapse;
  const uint32_t grain = parallel ? std::max<uint32_t>(4096, under[0] / 64) : 0;
  if (!parallel) reserve_huge(t.nodes, bin.size() / 4 + 1);
  struct Part {
    Pending root;
    uint32_t first_packet;
    BigVector<RtWideNode> nodes;
  };
  std::vector<Part> parts;
  PacketWriter top(bin, tris, t.packets.data(), 0);
  t.nodes.push_back(empty_wide_node());
  collapse_subtree(bin, width, leaf_like, std::ref(top), Pending{0, 0}, t.nodes, [&](const Pending& p) {
    if (p.wide == 0 || under[p.binary] > grain) return false;
    parts.push_back({p, top.next, {}});
    top.next += packets_under[p.binary];
    return true;
  });
  if (parts.empty()) return t;
  parallel_tasks(parts.size(), threads, under[0], [&](size_t k) {
    Part& part = parts[k];
    PacketWriter writer(bin, tris, t.packets.data(), part.first_packet);
    part.nodes.reserve(under[part.root.binary] / 8 + 16);  // wide nodes per triangle: 1/19 on the scans
    part.nodes.push_back(empty_wide_node());
    collapse_subtree(bin, width, leaf_like, std::ref(writer), Pending{0, part.root.binary}, part.nodes);
  });
  // Part k's node i > 0 goes to node_base[k] + i - 1, its node 0 to the slot reserved for it.
  std::vector<size_t> node_base(parts.size());
  size_t nodes = t.nodes.size();
  for (size_t k = 0; k < parts.size(); ++k) node_base[k] = nodes, nodes += parts[k].nodes.size() - 1;
  reserve_huge(t.nodes, nodes);
  t.nodes.resize(nodes);
  parallel_tasks(parts.size(), threads, under[0], [&](size_t k) {
    Part& part = parts[k];
    for (size_t i = 0; i < part.nodes.size(); ++i) {
      RtWideNode& n = part.nodes[i];
      for (int l = 0; l < RT_WIDTH; ++l)
        if (n.child[l] != RT_INVALID && leaf_size(n.meta[l]) == 0) n.child[l] = uint32_t(node_base[k] + n.child[l] - 1);
      t.nodes[i == 0 ? part.root.wide : node_base[k] + i - 1] = n;
    }
    BigVector<RtWideNode>().swap(part.nodes);
  });
  return t;
}

void collapse_tlas(const BigVector<RtNode>& bin, BigVector<RtWideNode>& out, int width) {
  check_width(width);
  out.clear();
  if (bin.empty()) return;
  out.push_back(empty_wide_node());
  collapse_subtree(bin, width, [](uint32_t) { return false; },
                   [&](uint32_t b) { return std::make_pair(bin[b].left_first, bin[b].count); }, Pending{0, 0}, out);
}

namespace {

/// The walk's decoding of a quantised plane: o + step * q in float (the product is exact).
float dequant(float o, float step, int q) {
  float s = step * float(q);
  return o + s;
}

float exp_step(uint32_t e) {
  int bits = int(e << 23);
  float f;
  std::memcpy(&f, &bits, 4);
  return f;
}

/// Quantises one axis of a node: the exponent whose 255 steps from o reach hi_max, and each
/// lane's planes rounded outwards against the decoding.
uint32_t quantize_axis(const float* lo, const float* hi, uint32_t lanes, float o, uchar_t* qlo, uchar_t* qhi) {
  float top = -kInf;
  for (int i = 0; i < RT_WIDTH; ++i)
    if (lanes >> i & 1u) top = std::max(top, hi[i]);
  double d = double(top) - double(o);
  int e = d > 0 ? int(std::ceil(std::log2(d / 255.0))) + 127 : 1;
  e = std::min(254, std::max(1, e));
  while (e < 254 && dequant(o, exp_step(uint32_t(e)), 255) < top) e++;
  while (e > 1 && dequant(o, exp_step(uint32_t(e - 1)), 255) >= top) e--;
  float step = exp_step(uint32_t(e));
  for (int i = 0; i < RT_WIDTH; ++i) {
    if (!(lanes >> i & 1u)) {
      qlo[i] = 255, qhi[i] = 0;
      continue;
    }
    int a = int(std::min(255.0, std::max(0.0, std::floor((double(lo[i]) - o) / step))));
    while (a > 0 && dequant(o, step, a) > lo[i]) a--;
    int b = int(std::min(255.0, std::max(0.0, std::ceil((double(hi[i]) - o) / step))));
    while (b < 255 && dequant(o, step, b) < hi[i]) b++;
    qlo[i] = uchar_t(a), qhi[i] = uchar_t(b);
  }
  return uint32_t(e);
}

}  // namespace

void quantize_wide(const RtWideNode* in, size_t first, size_t count, BigVector<RtQuantNode>& out) {
  for (size_t k = first; k < first + count; ++k) {
    const RtWideNode& n = in[k];
    RtQuantNode& q = out[k];
    uint32_t lanes = 0;
    float lo[3][RT_WIDTH], hi[3][RT_WIDTH], o[3] = {kInf, kInf, kInf};
    for (int i = 0; i < RT_WIDTH; ++i) {
      lo[0][i] = n.min_x[i], lo[1][i] = n.min_y[i], lo[2][i] = n.min_z[i];
      hi[0][i] = n.max_x[i], hi[1][i] = n.max_y[i], hi[2][i] = n.max_z[i];
      q.child[i] = n.child[i], q.meta[i] = n.meta[i];
      if (n.child[i] == RT_INVALID) continue;
      lanes |= 1u << i;
      for (int a = 0; a < 3; ++a) o[a] = std::min(o[a], lo[a][i]);
    }
    if (!lanes) o[0] = o[1] = o[2] = 0;
    q.o_x = o[0], q.o_y = o[1], q.o_z = o[2];
    uint32_t ex = quantize_axis(lo[0], hi[0], lanes, o[0], q.lo_x, q.hi_x);
    uint32_t ey = quantize_axis(lo[1], hi[1], lanes, o[1], q.lo_y, q.hi_y);
    uint32_t ez = quantize_axis(lo[2], hi[2], lanes, o[2], q.lo_z, q.hi_z);
    q.exps = ex | ey << 8 | ez << 16 | lanes << 24;
  }
}

void refit_wide(WideTree& t, const BigVector<RtTriangle>& tris) {
  std::vector<Aabb> packet_box(t.packets.size());
  for (size_t k = 0; k < t.packets.size(); ++k) {
    RtTriPacket& p = t.packets[k];
    for (int l = 0; l < RT_PACKET; ++l) {
      if (p.tri_index[l] == RT_INVALID) continue;
      const RtTriangle& tri = tris[p.tri_index[l]];
      p.v0[0][l] = tri.v0_x, p.v0[1][l] = tri.v0_y, p.v0[2][l] = tri.v0_z;
      p.v1[0][l] = tri.v1_x, p.v1[1][l] = tri.v1_y, p.v1[2][l] = tri.v1_z;
      p.v2[0][l] = tri.v2_x, p.v2[1][l] = tri.v2_y, p.v2[2][l] = tri.v2_z;
      packet_box[k].grow(Vec3{tri.v0_x, tri.v0_y, tri.v0_z});
      packet_box[k].grow(Vec3{tri.v1_x, tri.v1_y, tri.v1_z});
      packet_box[k].grow(Vec3{tri.v2_x, tri.v2_y, tri.v2_z});
    }
  }
  for (size_t k = t.nodes.size(); k-- > 0;) {
    RtWideNode& n = t.nodes[k];
    for (int i = 0; i < RT_WIDTH; ++i) {
      if (n.child[i] == RT_INVALID) continue;
      Aabb b;
      if (uint32_t size = leaf_size(n.meta[i])) {
        for (uint32_t p = n.child[i]; p < n.child[i] + size; ++p) b.grow(packet_box[p]);
      } else {
        for (int j = 0; j < RT_WIDTH; ++j) b.grow(lane_box(t.nodes[n.child[i]], j));
      }
      n.min_x[i] = b.min.x, n.min_y[i] = b.min.y, n.min_z[i] = b.min.z;
      n.max_x[i] = b.max.x, n.max_y[i] = b.max.y, n.max_z[i] = b.max.z;
    }
    order_lanes(n);
  }
}

WideStats wide_stats(const BigVector<RtWideNode>& nodes) {
  WideStats s;
  if (nodes.empty()) return s;
  Aabb root;
  for (int i = 0; i < RT_WIDTH; ++i) root.grow(lane_box(nodes[0], i));
  double root_area = root.half_area(), cost = root_area;  // the root node is always visited
  std::vector<int> depth(nodes.size(), 0);
  depth[0] = 1;
  s.nodes = nodes.size();
  for (size_t k = 0; k < nodes.size(); ++k) {
    const RtWideNode& n = nodes[k];
    s.depth = std::max(s.depth, depth[k]);
    for (int i = 0; i < RT_WIDTH; ++i) {
      if (n.child[i] == RT_INVALID) continue;
      s.lanes_used++;
      double a = lane_box(n, i).half_area();
      if (uint32_t size = leaf_size(n.meta[i])) {
        s.leaves++;
        s.packets += size;
        cost += a * size * double(kIntersectCost);
      } else {
        depth[n.child[i]] = depth[k] + 1;
        cost += a * double(kTraversalCost);
      }
    }
  }
  s.sah_cost = root_area > 0 ? cost / root_area : cost;
  return s;
}

void validate_wide(Span<RtWideNode> nodes, Span<RtTriPacket> packets, size_t tri_count, size_t mesh_triangles,
                   const std::string& where) {
  std::vector<uint8_t> depth(nodes.size(), 0);  // below RT_MAX_DEPTH + 2, as in Blas::from_arrays
  if (!nodes.empty()) depth[0] = 1;
  for (size_t k = 0; k < nodes.size(); ++k) {
    const RtWideNode& n = nodes[k];
    auto node = [k] { return "wide BVH node " + std::to_string(k); };  // made for an error only
    if (depth[k] == 0) throw Error(where, node() + " is not reachable from the root");
    if (depth[k] > RT_MAX_DEPTH) throw Error(where, "wide BVH deeper than the traversal stack");
    for (int q = 0; q < 4; ++q) {
      uint32_t slots = 0;
      for (int r = 0; r < RT_WIDTH; ++r) slots |= 1u << (n.meta[r] >> (RT_ORDER_SHIFT + 3 * q) & 7u);
      if (slots != (1u << RT_WIDTH) - 1u) throw Error(where, node() + " has an order row that is not a permutation");
    }
    for (int i = 0; i < RT_WIDTH; ++i) {
      uint32_t c = n.child[i], size = leaf_size(n.meta[i]);
      if (c == RT_INVALID) {
        if (size != 0 || !(n.min_x[i] == kInf && n.min_y[i] == kInf && n.min_z[i] == kInf &&
                                 n.max_x[i] == -kInf && n.max_y[i] == -kInf && n.max_z[i] == -kInf))
          throw Error(where, node() + " has an empty lane that is not empty");
      } else if (size > 0) {
        if (size_t(c) + size > packets.size()) throw Error(where, node() + " has a leaf outside the packet array");
      } else {
        if (c <= k || c >= nodes.size()) throw Error(where, node() + " has a child out of range");
        if (depth[c]) throw Error(where, "wide BVH node " + std::to_string(c) + " has more than one parent");
        depth[c] = uint8_t(depth[k] + 1);
      }
    }
  }
  for (const RtTriPacket& p : packets)
    for (int l = 0; l < RT_PACKET; ++l) {
      bool unused = p.tri_index[l] == RT_INVALID;
      if (unused != (p.prim_id[l] == RT_INVALID) || (!unused && (p.tri_index[l] >= tri_count || p.prim_id[l] >= mesh_triangles)))
        throw Error(where, "triangle packet refers to a triangle outside its mesh");
    }
}

}  // namespace clrt
