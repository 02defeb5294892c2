#include <algorithm>
#include <cstdio>
#include <cstring>

#include "app.h"

namespace clrt {

namespace {

/// Index of the first result whose bytes differ, or -1.
template <typename T>
long first_difference(const std::vector<T>& a, const std::vector<T>& b) {
  if (a.size() != b.size()) return long(std::min(a.size(), b.size()));
  for (size_t i = 0; i < a.size(); ++i)
    if (std::memcmp(&a[i], &b[i], sizeof(T)) != 0) return long(i);
  return -1;
}

double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

std::string mrays(size_t rays, double ms) { return format_significant(ms > 0 ? rays / (ms * 1e3) : 0.0); }

/// Traces the rays 1 + reps times (one pass when reps is 0), prints the first pass apart and
/// the median, min and max of the others, checks that every pass gave the first one's answers
/// and returns the last pass's.
template <typename T, typename Query>
std::vector<T> trace_passes(Device& device, const std::vector<Ray>& rays, int reps, Query query) {
  // Sized (and so touched) before the clock starts: the tracers' resize is then a no-op, and
  // the first pass times no page faults of its output.
  std::vector<T> first(rays.size()), out(reps ? rays.size() : 0);
  std::vector<double> kernel, transfer;
  for (int pass = 0; pass <= reps; ++pass) {
    std::vector<T>& dest = pass == 0 ? first : out;
    query(dest);
    const TraceTimings t = device.timings();
    if (pass == 0) {
      std::printf("%zu rays, %strace %.2f ms (transfers %.2f ms), %s Mrays/s\n", rays.size(),
                  reps ? "first pass: " : "", t.kernel_ms, t.transfer_ms, mrays(rays.size(), t.kernel_ms).c_str());
      print_clock_note(t.clock_note);
      if (!device.walk().empty()) std::printf("walk: %s\n", device.walk().c_str());
      continue;
    }
    kernel.push_back(t.kernel_ms);
    transfer.push_back(t.transfer_ms);
    long at = first_difference(first, out);
    if (at >= 0)
      throw Error(device.name(), "pass " + std::to_string(pass + 1) + " of the same rays gave another answer than the "
                                 "first, at ray " + std::to_string(at));
  }
  if (reps == 0) return first;
  print_clock_note(device.timings().clock_note);
  double fastest = *std::min_element(kernel.begin(), kernel.end());
  double slowest = *std::max_element(kernel.begin(), kernel.end());
  std::printf("%d timed passes after it: trace median %.2f ms (min %.2f, max %.2f; transfers median %.2f ms), %s Mrays/s "
              "(min %s, max %s); every pass gave the same answers\n",
              reps, median(kernel), fastest, slowest, median(transfer), mrays(rays.size(), median(kernel)).c_str(),
              mrays(rays.size(), slowest).c_str(), mrays(rays.size(), fastest).c_str());
  return out;
}

}  // namespace

void add_trace(CLI::App& app) {
  auto* cmd = app.add_subcommand("trace", "trace a ray file, write a hit (or occlusion) file");
  auto args = std::make_shared<SceneArgs>();
  auto dev = std::make_shared<DeviceArgs>();
  auto rays_path = std::make_shared<std::string>();
  auto hits_path = std::make_shared<std::string>();
  auto occlusion = std::make_shared<bool>(false);
  auto query = std::make_shared<std::string>("closest");
  auto mask_text = std::make_shared<std::string>();
  auto reps = std::make_shared<int>(0);
  args->add(cmd);
  dev->add(cmd);
  cmd->add_option("--rays", *rays_path, "input rays (32-byte records)")->required();
  cmd->add_option("--hits", *hits_path, "output hits (20-byte records) or occlusion bytes")->required();
  cmd->add_flag("--occlusion", *occlusion, "any-hit queries: one byte per ray, 1 = occluded (--query any)");
  cmd->add_option("--query", *query,
                  "closest (20-byte hit records), any (one byte per ray, 1 = occluded), all (every hit: 24-byte "
                  "records of the ray index as uint32 and its hit record, by ray, then t) or count (uint32 hits "
                  "per ray)")
      ->capture_default_str()
      ->check(CLI::IsMember({"closest", "any", "all", "count"}));
  cmd->add_option("--mask", *mask_text, "every ray's mask (an integer or 0x hex): it sees the instances whose "
                                        "masks share a bit with it");
  cmd->add_option("--reps", *reps,
                  "after the first pass (a warm-up, reported apart), N timed passes: median, min and max; "
                  "all must give the same answers")
      ->capture_default_str()
      ->check(CLI::Range(0, 1000));
  cmd->callback([=] {
    check_writable(*hits_path);  // before the work; write_file_atomic checks again
    RayMasks masks;
    if (!mask_text->empty()) masks.all = parse_mask(*mask_text, "--mask");
    Scene scene = args->load();
    std::vector<Ray> rays = read_ray_file(*rays_path);
    Device device = dev->make();
    double upload_ms = device.prepare(scene);
    if (!device.kernel_variant().empty())
      std::printf("kernel variant %s: build %.1f ms, scene upload %.1f ms\n", device.kernel_variant().c_str(),
                  device.compile_ms(), upload_ms);
    const std::string q = *occlusion ? "any" : *query;
    if (q == "any") {
      std::vector<uint8_t> flags = trace_passes<uint8_t>(device, rays, *reps, [&](std::vector<uint8_t>& o) {
        device.any(scene, rays.data(), rays.size(), o.data(), masks);
      });
      write_occlusion_file(*hits_path, flags.data(), flags.size());
    } else if (q == "count" || q == "all") {
      AllHits all;
      std::vector<uint32_t> counts = trace_passes<uint32_t>(device, rays, *reps, [&](std::vector<uint32_t>& c) {
        if (q == "count") {
          device.count(scene, rays.data(), rays.size(), c.data(), masks);
        } else {
          device.all(scene, rays.data(), rays.size(), all, SIZE_MAX, masks);
          std::copy(all.counts.begin(), all.counts.end(), c.begin());
        }
      });
      uint64_t total = 0;
      for (uint32_t c : counts) total += c;
      std::printf("%llu hits, %.3f a ray\n", (unsigned long long)total, rays.empty() ? 0.0 : double(total) / rays.size());
      if (q == "count") {
        write_file_atomic(*hits_path, counts.data(), counts.size() * sizeof(uint32_t));
      } else {
        std::vector<unsigned char> out(all.hits.size() * 24);
        for (size_t r = 0; r < rays.size(); ++r)
          for (uint64_t k = all.first[r]; k < all.first[r + 1]; ++k) {
            const uint32_t ray = uint32_t(r);
            std::memcpy(&out[24 * k], &ray, 4);
            std::memcpy(&out[24 * k + 4], &all.hits[k], sizeof(Hit));
          }
        write_file_atomic(*hits_path, out.data(), out.size());
      }
    } else {
      std::vector<Hit> hits = trace_passes<Hit>(device, rays, *reps, [&](std::vector<Hit>& h) {
        device.closest(scene, rays.data(), rays.size(), h.data(), masks);
      });
      write_hit_file(*hits_path, hits.data(), hits.size());
    }
  });
}

}  // namespace clrt
