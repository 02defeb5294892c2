#pragma once
/// Bottom-level acceleration structure: a binned SAH BVH over one mesh's triangles.
#include <vector>

#include "scene/mesh.h"
#include "sah_builder.h"
#include "wide.h"

namespace clrt {

class Blas {
 public:
  /// Builds over the mesh's triangles. Zero-area and non-finite triangles are left out: no
  /// ray can hit them, and they would only spoil the SAH.
  static Blas build(const Mesh& mesh, const BuildOptions& options = {});

  /// A BLAS from stored arrays (a .clrt file), validated so that traversal cannot leave the
  /// arrays: child pairs in range and after their parent, leaves inside the triangle array,
  /// prim ids below mesh_triangles, depth within RT_MAX_DEPTH. Throws Error(where, ...).
  /// The wide arrays are checked by validate_wide.
  static Blas from_arrays(BigVector<RtNode> nodes, BigVector<RtTriangle> tris, WideTree wide,
                          size_t mesh_triangles, const std::string& where,
                          BuildQuality quality = BuildQuality::medium);

  /// from_arrays' checks, on arrays anywhere (a BLAS's own, or its slice of a world's
  /// flattened arrays before their indices are made absolute).
  static void validate(Span<RtNode> nodes, Span<RtTriangle> tris, Span<RtWideNode> wide_nodes,
                       Span<RtTriPacket> packets, size_t mesh_triangles, const std::string& where);

  /// The sizes of a BLAS's four arrays.
  struct Sizes {
    size_t nodes = 0, tris = 0, wide_nodes = 0, packets = 0;
  };
  /// A BLAS whose arrays a World holds in its flattened arrays (a scene of several meshes
  /// loaded from a .clrt file: each array read into place once): its sizes, statistics,
  /// quality and bounds, and no arrays of its own until the World copies them back out
  /// (World::blases, before a refit). Reading its arrays before then is an internal error.
  static Blas held(const Sizes& sizes, const BuildStats& stats, BuildQuality quality, const Aabb& bounds);
  /// A held BLAS given its arrays back (validated when they were read).
  void restore(BigVector<RtNode> nodes, BigVector<RtTriangle> tris, WideTree wide);

  /// Recomputes all boxes and triangle vertices from new positions of the same topology
  /// (series part 4); the shapes of the binary tree and of the wide layout are kept.
  void refit(const Mesh& mesh);

  const BigVector<RtNode>& nodes() const { return arrays().nodes_; }
  const BigVector<RtTriangle>& triangles() const { return arrays().tris_; }
  /// The wide layout collapsed from the binary tree (collapse_blas).
  const WideTree& wide() const { return arrays().wide_; }
  /// True for a BLAS whose arrays its World holds (held()).
  bool is_held() const { return held_; }
  Sizes sizes() const {
    return held_ ? held_sizes_ : Sizes{nodes_.size(), tris_.size(), wide_.nodes.size(), wide_.packets.size()};
  }
  const BuildStats& stats() const { return stats_; }
  /// The quality the tree was built at.
  BuildQuality quality() const { return quality_; }
  /// Time of the last collapse into the wide layout.
  double collapse_ms() const { return collapse_ms_; }
  bool empty() const { return sizes().nodes == 0; }
  Aabb bounds() const { return held_ ? held_bounds_ : empty() ? Aabb{} : node_box(nodes_[0]); }
  size_t memory_bytes() const {
    const Sizes z = sizes();
    return z.nodes * sizeof(RtNode) + z.tris * sizeof(RtTriangle);
  }

 private:
  BigVector<RtNode> nodes_;
  BigVector<RtTriangle> tris_;
  WideTree wide_;
  BuildStats stats_;
  BuildQuality quality_ = BuildQuality::medium;
  double collapse_ms_ = 0;
  bool held_ = false;
  Sizes held_sizes_;
  Aabb held_bounds_;
  void collapse(int threads);
  const Blas& arrays() const;
};

/// Triangle record for triangle prim of a mesh.
RtTriangle make_triangle(const Mesh& mesh, uint32_t prim);

}  // namespace clrt
