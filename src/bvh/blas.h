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

  /// Recomputes all boxes and triangle vertices from new positions of the same topology
  /// (series part 4); the shapes of the binary tree and of the wide layout are kept.
  void refit(const Mesh& mesh);

  const BigVector<RtNode>& nodes() const { return nodes_; }
  const BigVector<RtTriangle>& triangles() const { return tris_; }
  /// The wide layout collapsed from the binary tree (collapse_blas).
  const WideTree& wide() const { return wide_; }
  const BuildStats& stats() const { return stats_; }
  /// The quality the tree was built at.
  BuildQuality quality() const { return quality_; }
  /// Time of the last collapse into the wide layout.
  double collapse_ms() const { return collapse_ms_; }
  bool empty() const { return nodes_.empty(); }
  Aabb bounds() const { return empty() ? Aabb{} : node_box(nodes_[0]); }
  size_t memory_bytes() const {
    return nodes_.size() * sizeof(RtNode) + tris_.size() * sizeof(RtTriangle);
  }

 private:
  BigVector<RtNode> nodes_;
  BigVector<RtTriangle> tris_;
  WideTree wide_;
  BuildStats stats_;
  BuildQuality quality_ = BuildQuality::medium;
  double collapse_ms_ = 0;
  void collapse(int threads);
};

/// Triangle record for triangle prim of a mesh.
RtTriangle make_triangle(const Mesh& mesh, uint32_t prim);

}  // namespace clrt
