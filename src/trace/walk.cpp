#include "walk.h"

#include <algorithm>
#include <cmath>


namespace clrt {

double coherent_groups(RaySpan rays, size_t samples, size_t& sampled, size_t lanes) {
  const size_t groups = lanes ? rays.size() / lanes : 0;
  sampled = 0;
  if (groups == 0 || samples == 0) return 0;
  const size_t step = std::max<size_t>(1, groups / samples);
  const double cos_limit = std::cos(0.25 * double(lanes) * M_PI / 180.0);  // 2 degrees for 8 lanes
  size_t coherent = 0;
  for (size_t g = 0; g < groups && sampled < samples; g += step, ++sampled) {
    const RtRay* r = &rays[g * lanes];
    int lead = -1;
    double lx = 0, ly = 0, lz = 0;
    bool ok = true;
    for (size_t i = 0; i < lanes && ok; ++i) {
      const double x = r[i].d_x, y = r[i].d_y, z = r[i].d_z, len = std::sqrt(x * x + y * y + z * z);
      if (!(len > 0) || !std::isfinite(len)) continue;  // invalid rays miss at once: they do not count
      if (lead < 0) {
        lead = int(i), lx = x / len, ly = y / len, lz = z / len;
        continue;
      }
      ok = (x < 0) == (lx < 0) && (y < 0) == (ly < 0) && (z < 0) == (lz < 0) &&
           (x * lx + y * ly + z * lz) / len >= cos_limit;
    }
    coherent += ok && lead >= 0;
  }
  return double(coherent) / double(sampled);
}

size_t image_row_width(RaySpan rays) {
  const size_t n = rays.size();
  if (n < 64) return 0;
  struct Dir {
    double x, y, z;
    bool ok;
  };
  auto dir = [&](size_t i) {
    const double x = rays[i].d_x, y = rays[i].d_y, z = rays[i].d_z, len = std::sqrt(x * x + y * y + z * z);
    if (!(len > 0) || !std::isfinite(len)) return Dir{0, 0, 0, false};
    return Dir{x / len, y / len, z / len, true};
  };
  // The distance between two rays' unit directions; -1 when either is invalid.
  auto step = [&](size_t a, size_t b) {
    const Dir p = dir(a), q = dir(b);
    if (!p.ok || !q.ok) return -1.0;
    return std::sqrt((p.x - q.x) * (p.x - q.x) + (p.y - q.y) * (p.y - q.y) + (p.z - q.z) * (p.z - q.z));
  };
  const double h0 = step(0, 1);
  if (!(h0 > 0)) return 0;
  size_t w = 0;
  double prev = h0;
  for (size_t i = 1; i + 1 < std::min<size_t>(n, size_t(1) << 16); ++i) {
    const double s = step(i, i + 1);
    if (s > 8 * prev) w = i + 1;                          // the row's end
    if (s > 8 * prev || !(s >= 0.5 * prev && s <= 2 * prev)) break;  // else a row's steps vary smoothly
    prev = s;
  }
  if (w < 16 || 2 * w > n) return 0;
  const size_t rows = n / w, samples = 64;
  for (size_t k = 0; k < samples; ++k) {
    const size_t row = k * (rows - 1) / samples, col = (k * 37) % (w - 1);
    const size_t at = row * w + col;
    const double h = step(at, at + 1), v = step(at, at + w), end = step(row * w + w - 1, row * w + w);
    if (h < 0 || v < 0 || end < 0) continue;  // invalid rays say nothing
    // a row down is as near as the next in the row, up to perspective (1 / cos of the angle
    // off the view axis); a row's end is far
    if (!(v <= 8 * h + 1e-12) || !(end > 8 * h)) return 0;
  }
  return w;
}

bool choose_packets(Packets mode, RaySpan rays, size_t lanes, const char* unsupported, std::string& walk) {
  if (unsupported) {
    walk = std::string("single rays (") + unsupported + ")";
    return false;
  }
  if (mode == Packets::off) {
    walk = "single rays (packets off)";
    return false;
  }
  if (mode == Packets::on) {
    walk = "packets of " + std::to_string(lanes) + " (packets on)";
    return true;
  }
  size_t sampled = 0;
  const double f = coherent_groups(rays, 256, sampled, lanes);
  const bool packets = f >= 0.5;
  walk = std::string(packets ? "packets of " + std::to_string(lanes) : "single rays") + " (coherent: " +
         std::to_string(int(std::lround(100 * f))) + "% of " + std::to_string(sampled) + " sampled groups)";
  return packets;
}

}  // namespace clrt
