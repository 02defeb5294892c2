#include "reinsert.h"

#include <algorithm>
#include <cmath>
#include <utility>

namespace clrt {

namespace {

constexpr uint32_t kNone = 0xffffffffu;

/// A node of the working tree: its box, parent and children by 32-bit index, its height (a
/// leaf is 1) and, for a leaf, the index of its input node. 48 bytes, pointer-free.
struct WorkNode {
  float lo[3];
  uint32_t parent;
  float hi[3];
  uint32_t height;
  uint32_t child[2];
  uint32_t leaf;  // input node of a leaf; kNone for an inner node
  float area;     // half surface area of the box
};

float half_area(const float lo[3], const float hi[3]) {
  const float x = hi[0] - lo[0], y = hi[1] - lo[1], z = hi[2] - lo[2];
  if (!(x >= 0 && y >= 0 && z >= 0)) return 0.0f;
  return x * y + y * z + z * x;
}

/// Half area of the union of two nodes' boxes.
float union_area(const WorkNode& a, const WorkNode& b) {
  float lo[3], hi[3];
  for (int k = 0; k < 3; ++k) lo[k] = std::min(a.lo[k], b.lo[k]), hi[k] = std::max(a.hi[k], b.hi[k]);
  return half_area(lo, hi);
}

/// A candidate of the insertion search: a node, the area its ancestors grow by when the
/// subtree goes below it (the paper's induced cost), and its depth.
struct Candidate {
  float induced;
  uint32_t node, depth;
  bool operator<(const Candidate& o) const { return induced > o.induced; }  // min-heap
};

/// The working tree and the removal and insertion steps of Bittner et al. 2013.
class Optimizer {
 public:
  Optimizer(const BigVector<RtNode>& nodes, int max_depth)
      : max_depth_(max_depth), stuck_(nodes.size(), 0) {
    // First touch of fresh pages dominates on virtual machines: ask for huge pages first.
    reserve_huge(nodes_, nodes.size());
    nodes_.resize(nodes.size());
    // The input is canonical: children follow their parents, so one reverse sweep sets the
    // heights and the inner boxes.
    for (size_t i = nodes.size(); i-- > 0;) {
      const RtNode& in = nodes[i];
      WorkNode& w = nodes_[i];
      if (in.count > 0) {
        w.lo[0] = in.min_x, w.lo[1] = in.min_y, w.lo[2] = in.min_z;
        w.hi[0] = in.max_x, w.hi[1] = in.max_y, w.hi[2] = in.max_z;
        w.height = 1;
        w.child[0] = w.child[1] = kNone;
        w.leaf = uint32_t(i);
        w.area = half_area(w.lo, w.hi);
        leaf_cost_ += double(kIntersectCost) * w.area * in.count;
      } else {
        w.child[0] = in.left_first, w.child[1] = in.left_first + 1;
        w.leaf = kNone;
        nodes_[w.child[0]].parent = nodes_[w.child[1]].parent = uint32_t(i);
        update(w);
      }
    }
    nodes_[0].parent = kNone;
  }

  /// The SAH cost before normalisation, as tree_stats sums it.
  double cost() const {
    double inner = 0;
    for (const WorkNode& w : nodes_)
      if (w.leaf == kNone) inner += w.area;
    return leaf_cost_ + double(kTraversalCost) * inner;
  }
  int depth() const { return int(nodes_[root_].height); }

  /// One pass: the `fraction` least efficient inner nodes below the root (largest M_sum *
  /// M_min * M_area, ties by index), each removed and its children reinserted.
  void pass(float fraction) {
    std::vector<std::pair<float, uint32_t>>& measure = measure_;
    measure.clear();
    for (uint32_t i = 0; i < nodes_.size(); ++i) {
      const WorkNode& w = nodes_[i];
      if (w.leaf != kNone || w.parent == kNone || stuck_[i]) continue;
      const float a = nodes_[w.child[0]].area, b = nodes_[w.child[1]].area;
      const float tiny = 1e-30f;
      const float m_sum = w.area / std::max(a + b, tiny), m_min = w.area / std::max(std::min(a, b), tiny);
      measure.push_back({m_sum * m_min * w.area, i});
    }
    const size_t k = std::min(measure.size(), size_t(std::ceil(double(fraction) * measure.size())));
    auto larger = [](const std::pair<float, uint32_t>& x, const std::pair<float, uint32_t>& y) {
      return x.first > y.first || (x.first == y.first && x.second < y.second);
    };
    std::nth_element(measure.begin(), measure.begin() + k, measure.end(), larger);
    std::sort(measure.begin(), measure.begin() + k, larger);
    for (size_t j = 0; j < k; ++j) {
      // Slots are reused as inner nodes, so an index in the batch is still an inner node,
      // though maybe another one; only the root cannot be removed.
      const uint32_t n = measure[j].second;
      if (nodes_[n].parent == kNone) continue;
      const uint32_t p = nodes_[n].parent;
      const uint32_t a0 = nodes_[n].child[0], b0 = nodes_[n].child[1];
      uint32_t a = a0, b = b0;
      const uint32_t s = nodes_[p].child[nodes_[p].child[0] == n ? 1 : 0];
      const bool n_first = nodes_[p].child[0] == n;
      double delta = remove(n) - nodes_[n].area;
      if (nodes_[a].area < nodes_[b].area) std::swap(a, b);
      delta += insert(a, n);
      delta += insert(b, p);
      // Greedy placement of the first child can leave the second a poor place: a change that
      // does not lower the cost is undone (insertions taken back in reverse order).
      if (delta >= 0) {
        remove(b);
        remove(a);
        WorkNode& w = nodes_[n];
        w.child[0] = a0, w.child[1] = b0;
        w.leaf = kNone;
        nodes_[a].parent = nodes_[b].parent = n;
        update(w);
        WorkNode& q = nodes_[p];
        q.child[0] = n_first ? n : s, q.child[1] = n_first ? s : n;
        attach(p, nodes_[s].parent, s);
        nodes_[n].parent = nodes_[s].parent = p;
        refit(p);
        stuck_[n] = 1;
      }
    }
  }

  /// The canonical tree, depth first: a pair of children gets its slots when its parent is
  /// laid out, leaves get consecutive ranges of the new order.
  BuiltTree flatten(const BuiltTree& in) const {
    BuiltTree out;
    reserve_huge(out.nodes, nodes_.size());
    out.nodes.resize(nodes_.size());
    reserve_huge(out.order, in.order.size());
    std::vector<std::pair<uint32_t, uint32_t>> stack{{root_, 0}};
    uint32_t next = 1;
    while (!stack.empty()) {
      const auto [w, o] = stack.back();
      stack.pop_back();
      const WorkNode& n = nodes_[w];
      RtNode& r = out.nodes[o];
      if (n.leaf != kNone) {
        r = in.nodes[n.leaf];
        r.left_first = uint32_t(out.order.size());
        const auto first = in.order.begin() + in.nodes[n.leaf].left_first;
        out.order.insert(out.order.end(), first, first + r.count);
        continue;
      }
      r.min_x = n.lo[0], r.min_y = n.lo[1], r.min_z = n.lo[2];
      r.max_x = n.hi[0], r.max_y = n.hi[1], r.max_z = n.hi[2];
      r.left_first = next;
      r.count = 0;
      stack.push_back({n.child[1], next + 1});
      stack.push_back({n.child[0], next});
      next += 2;
    }
    return out;
  }

 private:
  std::vector<WorkNode> nodes_;
  std::vector<Candidate> heap_;
  std::vector<std::pair<float, uint32_t>> measure_;  // inefficiency and node, per pass
  uint32_t root_ = 0;
  int max_depth_;
  double leaf_cost_ = 0;
  std::vector<uint8_t> stuck_;  // 1 where removing the node did not pay: not selected again

  /// Sets an inner node's box, area and height from its children; true when any changed.
  bool update(WorkNode& w) {
    const WorkNode &a = nodes_[w.child[0]], &b = nodes_[w.child[1]];
    bool changed = false;
    for (int k = 0; k < 3; ++k) {
      const float lo = std::min(a.lo[k], b.lo[k]), hi = std::max(a.hi[k], b.hi[k]);
      changed |= lo != w.lo[k] || hi != w.hi[k];
      w.lo[k] = lo, w.hi[k] = hi;
    }
    const uint32_t height = 1 + std::max(a.height, b.height);
    changed |= height != w.height;
    w.height = height;
    w.area = half_area(w.lo, w.hi);
    return changed;
  }

  /// Updates node i and its ancestors up to the first that does not change; returns how much
  /// their areas grew in all.
  double refit(uint32_t i) {
    double grown = 0;
    for (bool first = true; i != kNone; i = nodes_[i].parent, first = false) {
      const float before = nodes_[i].area;
      if (!update(nodes_[i]) && !first) break;
      grown += double(nodes_[i].area) - before;
    }
    return grown;
  }

  /// Puts node f where node x was below g (kNone: x was the root).
  void attach(uint32_t f, uint32_t g, uint32_t x) {
    nodes_[f].parent = g;
    if (g == kNone) {
      root_ = f;
    } else {
      WorkNode& p = nodes_[g];
      p.child[p.child[0] == x ? 0 : 1] = f;
    }
  }

  /// Detaches node n (not the root) and its parent: the sibling takes the parent's place. Both
  /// slots are then free for insert; n's children stay as they were. Returns the change of
  /// the tree's total inner area, n's subtree left out.
  double remove(uint32_t n) {
    const uint32_t p = nodes_[n].parent, g = nodes_[p].parent;
    const uint32_t s = nodes_[p].child[nodes_[p].child[0] == n ? 1 : 0];
    double delta = -double(nodes_[p].area);
    attach(s, g, p);
    if (g != kNone) delta += refit(g);
    return delta;
  }

  /// The node below which subtree l (detached) adds the least area to the tree, among those
  /// where the depth stays within max_depth: the branch and bound of Bittner et al. 2013
  /// (their Algorithm 2). kNone when there is none.
  uint32_t best_position(uint32_t l) {
    const WorkNode& sub = nodes_[l];
    float best = INFINITY;
    uint32_t best_node = kNone;
    heap_.clear();
    heap_.push_back({0.0f, root_, 1});
    while (!heap_.empty()) {
      std::pop_heap(heap_.begin(), heap_.end());
      const Candidate c = heap_.back();
      heap_.pop_back();
      // Any node below costs at least its induced cost plus the new parent's area >= A(l).
      if (c.induced + sub.area >= best) break;
      const WorkNode& x = nodes_[c.node];
      const float cost = c.induced + union_area(x, sub);
      if (cost < best && c.depth + std::max(sub.height, x.height) <= uint32_t(max_depth_))
        best = cost, best_node = c.node;
      const float below = cost - x.area;
      if (x.leaf == kNone && below + sub.area < best) {
        for (uint32_t ch : x.child) {
          heap_.push_back({below, ch, c.depth + 1});
          std::push_heap(heap_.begin(), heap_.end());
        }
      }
    }
    return best_node;
  }

  /// Inserts detached subtree l with free slot f as its new parent, at best_position. Returns
  /// the growth of the inner nodes' total area, f's included; where no position keeps the
  /// depth, it inserts at the root and returns infinity, so that the caller undoes it.
  double insert(uint32_t l, uint32_t f) {
    uint32_t x = best_position(l);
    const bool placed = x != kNone;
    if (!placed) x = root_;
    WorkNode& w = nodes_[f];
    w.child[0] = x, w.child[1] = l;
    w.leaf = kNone;
    w.area = 0;
    attach(f, nodes_[x].parent, x);
    nodes_[x].parent = nodes_[l].parent = f;
    const double grown = refit(f);
    return placed ? grown : INFINITY;
  }
};

}  // namespace

void reinsert_optimize(BuiltTree& tree, const ReinsertOptions& options) {
  if (tree.nodes.size() < 5 || options.max_passes <= 0 || options.batch_fraction <= 0) return;
  const int max_depth = std::max(1, options.max_depth);
  Optimizer opt(tree.nodes, max_depth);
  double cost = opt.cost();
  for (int p = 0; p < options.max_passes; ++p) {
    // Each change is kept only where it lowers the cost and keeps the depth, so passes never
    // make the tree worse (but for rounding, which the check below catches).
    opt.pass(options.batch_fraction);
    const double after = opt.cost();
    const bool small = !(cost - after >= double(options.min_gain) * cost);
    cost = after;
    if (small) break;
  }
  BuiltTree out = opt.flatten(tree);
  const BuildStats old_stats = tree_stats(tree.nodes), new_stats = tree_stats(out.nodes);
  if (new_stats.depth <= max_depth && new_stats.sah_cost < old_stats.sah_cost) tree = std::move(out);
}

}  // namespace clrt
