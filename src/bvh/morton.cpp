#include "morton.h"

#include <algorithm>

#include "sah_builder.h"

namespace clrt {

uint32_t morton30(Vec3 p) {
  auto spread = [](uint32_t v) {
    v = (v * 0x00010001u) & 0xFF0000FFu;
    v = (v * 0x00000101u) & 0x0F00F00Fu;
    v = (v * 0x00000011u) & 0xC30C30C3u;
    v = (v * 0x00000005u) & 0x49249249u;
    return v;
  };
  auto q = [](float x) { return uint32_t(std::min(1023.0f, std::max(0.0f, x * 1024.0f))); };
  return (spread(q(p.x)) << 2) | (spread(q(p.y)) << 1) | spread(q(p.z));
}

std::vector<uint64_t> morton_sorted(const std::vector<Aabb>& boxes, int threads) {
  const size_t n = boxes.size();
  // Pieces of the input, a function of its size alone: each counts, codes and scatters its
  // own part, so the passes run in parallel and the order is the same for every thread count.
  const size_t pieces = std::clamp<size_t>(n / 16384, 1, 64);
  auto piece_begin = [&](size_t j) { return n * j / pieces; };
  std::vector<Aabb> piece_centres(pieces);
  std::vector<uint32_t> piece_valid(pieces + 1, 0);
  parallel_tasks(pieces, threads, n, [&](size_t j) {
    Aabb c;
    uint32_t valid = 0;
    for (size_t i = piece_begin(j); i < piece_begin(j + 1); ++i)
      if (box_ok(boxes[i])) c.grow(boxes[i].center()), valid++;
    piece_centres[j] = c, piece_valid[j + 1] = valid;
  });
  Aabb centres;
  for (size_t j = 0; j < pieces; ++j) centres.grow(piece_centres[j]), piece_valid[j + 1] += piece_valid[j];
  const size_t m = piece_valid[pieces];
  // (code, index) pairs of the valid boxes in index order.
  std::vector<uint64_t> keys(m), other(m);
  const Vec3 ext = centres.extent();
  parallel_tasks(pieces, threads, n, [&](size_t j) {
    size_t k = piece_valid[j];
    for (size_t i = piece_begin(j); i < piece_begin(j + 1); ++i) {
      if (!box_ok(boxes[i])) continue;
      Vec3 c = boxes[i].center() - centres.min;
      Vec3 p{ext.x > 0 ? c.x / ext.x : 0, ext.y > 0 ? c.y / ext.y : 0, ext.z > 0 ? c.z / ext.z : 0};
      keys[k++] = uint64_t(morton30(p)) << 32 | uint64_t(i);
    }
  });
  // Stable counting passes over the code's three 10-bit digits; piece p's items of digit d
  // go after those of every earlier digit and of earlier pieces with digit d.
  const size_t sort_pieces = std::clamp<size_t>(m / 16384, 1, 64);
  auto sort_begin = [&](size_t j) { return m * j / sort_pieces; };
  std::vector<uint32_t> start(sort_pieces * 1024);
  for (int shift = 32; shift < 62; shift += 10) {
    std::fill(start.begin(), start.end(), 0u);
    parallel_tasks(sort_pieces, threads, m, [&](size_t j) {
      uint32_t* h = &start[j * 1024];
      for (size_t i = sort_begin(j); i < sort_begin(j + 1); ++i) h[keys[i] >> shift & 1023]++;
    });
    uint32_t sum = 0;
    for (size_t d = 0; d < 1024; ++d)
      for (size_t j = 0; j < sort_pieces; ++j) {
        uint32_t c = start[j * 1024 + d];
        start[j * 1024 + d] = sum, sum += c;
      }
    parallel_tasks(sort_pieces, threads, m, [&](size_t j) {
      uint32_t* h = &start[j * 1024];
      for (size_t i = sort_begin(j); i < sort_begin(j + 1); ++i) other[h[keys[i] >> shift & 1023]++] = keys[i];
    });
    keys.swap(other);
  }
  return keys;
}

}  // namespace clrt
