#pragma once
/// Ray and hit files: back-to-back little-endian records. Ray: 8 float32 {ox, oy, oz, tmin,
/// dx, dy, dz, tmax} (32 bytes, RtRay). Hit: {float t, u, v; uint32 instance, primitive}
/// (20 bytes); a miss has t = +inf and both ids 0xFFFFFFFF. Occlusion: one uint8 per ray.
#include <string>
#include <vector>

#include "rt_types.h"

namespace clrt {

constexpr size_t kHitRecordBytes = 20;

/// Throws Error(path, ...) on a big-endian host: the record files are little-endian.
void require_little_endian(const std::string& path);
/// The bytes of a file of back-to-back records of `record_bytes` each; throws Error(path, ...)
/// when its size is not a multiple of that or the host is big-endian. `what` names the record.
std::string read_record_file(const std::string& path, size_t record_bytes, const char* what);

std::vector<RtRay> read_rays(const std::string& path);
void write_rays(const std::string& path, const std::vector<RtRay>& rays);
std::vector<RtHit> read_hits(const std::string& path);
void write_hits(const std::string& path, const std::vector<RtHit>& hits);
void write_occlusion(const std::string& path, const std::vector<uint8_t>& occluded);

}  // namespace clrt
