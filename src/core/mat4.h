#pragma once
/// Affine 4x4 transforms in double precision, row-major, last row 0 0 0 1.
#include <array>

#include "aabb.h"
#include "vec.h"

namespace clrt {

struct Mat4 {
  std::array<double, 16> m{1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1};
  double operator()(int r, int c) const { return m[r * 4 + c]; }
  double& operator()(int r, int c) { return m[r * 4 + c]; }

  static Mat4 identity() { return {}; }
  static Mat4 translate(const Vec3d& t);
  static Mat4 scale(const Vec3d& s);
  /// Rotation by degrees about an axis (normalised here; must be non-zero).
  static Mat4 rotate(const Vec3d& axis, double degrees);
  /// Rotation by the quaternion (x, y, z, w), normalised here (must be non-zero).
  static Mat4 quaternion(double x, double y, double z, double w);

  Mat4 operator*(const Mat4& b) const;
  Vec3d point(const Vec3d& p) const;
  Vec3d vector(const Vec3d& v) const;
  double det3() const;  ///< determinant of the upper 3x3
  bool is_identity() const;
  /// Inverse of the affine matrix (upper 3x3 by cofactors, in double).
  Mat4 inverse() const;
  /// Condition number of the upper 3x3 in the infinity norm: ||A|| * ||A^-1||.
  double condition() const;
  /// Condition number of the upper 3x3 with its columns scaled to unit length: 1 (up to the
  /// norm's factor of at most 3) for any rotation times any axis scale, large when the
  /// transform squashes a direction that mixes the object axes (shear-like).
  double shape_condition() const;
  /// Box around the 8 transformed corners of b.
  Aabb transform_box(const Aabb& b) const;
};

}  // namespace clrt
