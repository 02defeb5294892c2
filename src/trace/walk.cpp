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
