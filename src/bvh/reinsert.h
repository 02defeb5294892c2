#pragma once
/// Tree optimisation by reinsertion (Bittner, Hapala and Havran, "Fast insertion-based
/// optimization of bounding volume hierarchies", Computer Graphics Forum 32(1), 2013): the
/// second stage of the "high" build quality, run on the canonical tree of sah_builder.h.
#include "sah_builder.h"

namespace clrt {

/// How much work reinsert_optimize may do. Work is counted in removed nodes, never in time, so
/// the tree is the same on every machine, load and run. The defaults were measured on the
/// high build's spatial-split tree of the 871k dragon (SAH 48.007; reinsertion ms / SAH): one
/// pass of 1% 78 / 47.81, of 2% 98 / 47.79, of 5% 162 / 47.73, two of 2% 156 / 47.74, three
/// of 5% 402 / 47.56. One pass of 2% takes most of the gain per millisecond; the fixed cost of
/// a pass (the tree's arrays, the inefficiency sort) is about 60 ms there.
struct ReinsertOptions {
  int max_passes = 1;            ///< passes at most
  float batch_fraction = 0.02f;  ///< inner nodes removed and reinserted per pass (the least efficient)
  float min_gain = 0.0005f;      ///< stop after a pass lowering the SAH cost by less than this fraction
  int max_depth = RT_MAX_DEPTH;  ///< root is depth 1; a reinsertion that would go deeper is not taken
};

/// Lowers the SAH cost of a canonical tree by removing subtrees and reinserting them where the
/// SAH cost grows least (Bittner, Hapala and Havran 2013). Each pass takes the batch_fraction
/// inner nodes with the largest inefficiency, the paper's M_sum * M_min * M_area, and for each
/// removes it and its parent (the sibling takes the parent's place), then reinserts its two
/// children, each at the node where the total surface area grows least, found by the paper's
/// branch-and-bound search over induced costs with a priority queue. Passes stop after
/// max_passes or one that gains less than min_gain. Leaves are never split or merged: each
/// keeps its primitives (duplicated references included) and its box as given, which may be
/// tighter than its primitives' boxes (spatial splits); inner boxes become the unions of their
/// children. The result is canonical again, laid out depth first (child pairs after their
/// parent, leaf ranges in order), no deeper than max_depth, and its tree_stats SAH cost is
/// never higher than the input's: the input is kept where it would be. Single-threaded; the
/// result depends on the tree and the options only.
void reinsert_optimize(BuiltTree& tree, const ReinsertOptions& options = {});

}  // namespace clrt
