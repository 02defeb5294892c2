#include "ray_io.h"

#include <cstring>

#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

static_assert(sizeof(RtRay) == 32, "ray record");

void require_little_endian(const std::string& path) {
  uint32_t one = 1;
  unsigned char b;
  std::memcpy(&b, &one, 1);
  if (b != 1) throw Error(path, "ray and hit files need a little-endian host");
}

std::string read_record_file(const std::string& path, size_t record_bytes, const char* what) {
  require_little_endian(path);
  std::string data = read_file(path);
  if (data.size() % record_bytes != 0)
    throw Error(path, "size " + std::to_string(data.size()) + " is not a multiple of the " +
                          std::to_string(record_bytes) + "-byte " + what + " record");
  return data;
}

std::vector<RtRay> read_rays(const std::string& path) {
  std::string data = read_record_file(path, sizeof(RtRay), "ray");
  std::vector<RtRay> rays(data.size() / sizeof(RtRay));
  if (!rays.empty()) std::memcpy(rays.data(), data.data(), data.size());
  return rays;
}

void write_rays(const std::string& path, const std::vector<RtRay>& rays) {
  require_little_endian(path);
  write_file_atomic(path, rays.data(), rays.size() * sizeof(RtRay));
}

std::vector<RtHit> read_hits(const std::string& path) {
  std::string data = read_record_file(path, kHitRecordBytes, "hit");
  std::vector<RtHit> hits(data.size() / kHitRecordBytes);
  for (size_t i = 0; i < hits.size(); ++i) {
    RtHit h{};
    std::memcpy(&h, data.data() + i * kHitRecordBytes, kHitRecordBytes);
    hits[i] = h;
  }
  return hits;
}

void write_hits(const std::string& path, const std::vector<RtHit>& hits) {
  require_little_endian(path);
  std::string data(hits.size() * kHitRecordBytes, '\0');
  for (size_t i = 0; i < hits.size(); ++i) std::memcpy(&data[i * kHitRecordBytes], &hits[i], kHitRecordBytes);
  write_file_atomic(path, data);
}

void write_occlusion(const std::string& path, const std::vector<uint8_t>& occluded) {
  write_file_atomic(path, occluded.data(), occluded.size());
}

}  // namespace clrt
