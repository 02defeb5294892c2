#include "mat4.h"

#include <cmath>

namespace clrt {

Mat4 Mat4::translate(const Vec3d& t) {
  Mat4 r;
  r(0, 3) = t.x;
  r(1, 3) = t.y;
  r(2, 3) = t.z;
  return r;
}

Mat4 Mat4::scale(const Vec3d& s) {
  Mat4 r;
  r(0, 0) = s.x;
  r(1, 1) = s.y;
  r(2, 2) = s.z;
  return r;
}

Mat4 Mat4::rotate(const Vec3d& axis, double degrees) {
  Vec3d a = normalize(axis);
  double rad = degrees * M_PI / 180.0, c = std::cos(rad), s = std::sin(rad), k = 1 - c;
  Mat4 r;
  r(0, 0) = c + a.x * a.x * k;
  r(0, 1) = a.x * a.y * k - a.z * s;
  r(0, 2) = a.x * a.z * k + a.y * s;
  r(1, 0) = a.y * a.x * k + a.z * s;
  r(1, 1) = c + a.y * a.y * k;
  r(1, 2) = a.y * a.z * k - a.x * s;
  r(2, 0) = a.z * a.x * k - a.y * s;
  r(2, 1) = a.z * a.y * k + a.x * s;
  r(2, 2) = c + a.z * a.z * k;
  return r;
}

Mat4 Mat4::quaternion(double x, double y, double z, double w) {
  double n = std::sqrt(x * x + y * y + z * z + w * w);
  x /= n, y /= n, z /= n, w /= n;
  Mat4 r;
  r(0, 0) = 1 - 2 * (y * y + z * z);
  r(0, 1) = 2 * (x * y - z * w);
  r(0, 2) = 2 * (x * z + y * w);
  r(1, 0) = 2 * (x * y + z * w);
  r(1, 1) = 1 - 2 * (x * x + z * z);
  r(1, 2) = 2 * (y * z - x * w);
  r(2, 0) = 2 * (x * z - y * w);
  r(2, 1) = 2 * (y * z + x * w);
  r(2, 2) = 1 - 2 * (x * x + y * y);
  return r;
}

Mat4 Mat4::operator*(const Mat4& b) const {
  Mat4 r;
  for (int i = 0; i < 4; ++i)
    for (int j = 0; j < 4; ++j) {
      double s = 0;
      for (int k = 0; k < 4; ++k) s += (*this)(i, k) * b(k, j);
      r(i, j) = s;
    }
  return r;
}

Vec3d Mat4::point(const Vec3d& p) const {
  return {m[0] * p.x + m[1] * p.y + m[2] * p.z + m[3], m[4] * p.x + m[5] * p.y + m[6] * p.z + m[7],
          m[8] * p.x + m[9] * p.y + m[10] * p.z + m[11]};
}

Vec3d Mat4::vector(const Vec3d& v) const {
  return {m[0] * v.x + m[1] * v.y + m[2] * v.z, m[4] * v.x + m[5] * v.y + m[6] * v.z,
          m[8] * v.x + m[9] * v.y + m[10] * v.z};
}

double Mat4::det3() const {
  const Mat4& a = *this;
  return a(0, 0) * (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1)) -
         a(0, 1) * (a(1, 0) * a(2, 2) - a(1, 2) * a(2, 0)) +
         a(0, 2) * (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0));
}

bool Mat4::is_identity() const { return m == Mat4{}.m; }

Mat4 Mat4::inverse() const {
  const Mat4& a = *this;
  double inv_det = 1.0 / det3();
  Mat4 r;
  r(0, 0) = (a(1, 1) * a(2, 2) - a(1, 2) * a(2, 1)) * inv_det;
  r(0, 1) = (a(0, 2) * a(2, 1) - a(0, 1) * a(2, 2)) * inv_det;
  r(0, 2) = (a(0, 1) * a(1, 2) - a(0, 2) * a(1, 1)) * inv_det;
  r(1, 0) = (a(1, 2) * a(2, 0) - a(1, 0) * a(2, 2)) * inv_det;
  r(1, 1) = (a(0, 0) * a(2, 2) - a(0, 2) * a(2, 0)) * inv_det;
  r(1, 2) = (a(0, 2) * a(1, 0) - a(0, 0) * a(1, 2)) * inv_det;
  r(2, 0) = (a(1, 0) * a(2, 1) - a(1, 1) * a(2, 0)) * inv_det;
  r(2, 1) = (a(0, 1) * a(2, 0) - a(0, 0) * a(2, 1)) * inv_det;
  r(2, 2) = (a(0, 0) * a(1, 1) - a(0, 1) * a(1, 0)) * inv_det;
  for (int i = 0; i < 3; ++i)
    r(i, 3) = -(r(i, 0) * a(0, 3) + r(i, 1) * a(1, 3) + r(i, 2) * a(2, 3));
  return r;
}

double Mat4::condition() const {
  auto norm = [](const Mat4& a) {
    double n = 0;
    for (int i = 0; i < 3; ++i)
      n = std::max(n, std::fabs(a(i, 0)) + std::fabs(a(i, 1)) + std::fabs(a(i, 2)));
    return n;
  };
  double d = det3();
  if (d == 0 || !std::isfinite(d)) return INFINITY;
  return norm(*this) * norm(inverse());
}

double Mat4::shape_condition() const {
  Mat4 n = *this;
  for (int c = 0; c < 3; ++c) {
    double len = std::sqrt(n(0, c) * n(0, c) + n(1, c) * n(1, c) + n(2, c) * n(2, c));
    if (!(len > 0)) return INFINITY;
    for (int r = 0; r < 3; ++r) n(r, c) /= len;
  }
  return n.condition();
}

Aabb Mat4::transform_box(const Aabb& b) const {
  Aabb r;
  if (b.empty()) return r;
  for (int i = 0; i < 8; ++i) {
    Vec3d c{(i & 1) ? b.max.x : b.min.x, (i & 2) ? b.max.y : b.min.y, (i & 4) ? b.max.z : b.min.z};
    Vec3d p = point(c);
    // Round outward so the float box really contains the exact transformed corner.
    r.grow(Vec3(std::nextafter(float(p.x), -INFINITY), std::nextafter(float(p.y), -INFINITY),
                std::nextafter(float(p.z), -INFINITY)));
    r.grow(Vec3(std::nextafter(float(p.x), INFINITY), std::nextafter(float(p.y), INFINITY),
                std::nextafter(float(p.z), INFINITY)));
  }
  return r;
}

}  // namespace clrt
