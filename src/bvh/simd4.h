#pragma once
/// The builders' four-float boxes on the project's SIMD layer (kernels/rt_simd.h: GCC/Clang
/// vector extensions, SSE on x86, whatever the target has elsewhere).
#include <cstdint>
#include <cstring>

#include "rt_simd.h"

namespace clrt {
namespace simd4 {

/// Four floats of the project's SIMD layer (kernels/rt_simd.h: GCC/Clang vector extensions,
/// SSE on x86, whatever the target has elsewhere), with the few operations the builder needs;
/// the fourth lane is ignored by every result that matters. Masks are rt_int4 (-1 / 0).
typedef rt_float4 F4;
typedef rt_int4 M4;
inline F4 load4(const float* p) { return rt_load4(p); }
inline F4 splat4(float x) { return rt_splat4(x); }
inline F4 make4(float x, float y, float z, float w) { return rt_set4(x, y, z, w); }
/// Lane-wise a < b ? a : b and a > b ? a : b (so a NaN in a gives b).
inline F4 vmin(F4 a, F4 b) { return RT_SELECT4(b, a, a < b); }
inline F4 vmax(F4 a, F4 b) { return RT_SELECT4(b, a, a > b); }
/// Zeroes the fourth lane.
inline F4 xyz0(F4 a) { return RT_SELECT4(splat4(0.0f), a, rt_iset4(-1, -1, -1, 0)); }
inline void store4(float* p, F4 a) { RT_STORE4(a, p); }
/// out[i] = 16 * int(k[i]) + 4 * i (k[i] in [0, 2^27)): the byte offset of entry [k[i]][i] of
/// a uint32_t[][4] table, and an eighth of that of a 32-byte [][4] table.
inline void bin_offsets4(F4 k, uint32_t* out) {
  rt_int4 o = (__builtin_convertvector(k, rt_int4) << 4) + rt_iset4(0, 4, 8, 12);
  std::memcpy(out, &o, sizeof o);
}
/// Four counts (each below 2^31) as floats.
inline F4 counts4(const uint32_t* c) {
  return __builtin_convertvector(rt_load4i(reinterpret_cast<const int*>(c)), F4);
}
/// Lane-wise a < b and a == b (false for NaN), and the selection m ? a : b.
inline M4 less4(F4 a, F4 b) { return a < b; }
inline M4 equal4(F4 a, F4 b) { return a == b; }
inline F4 select4(M4 m, F4 a, F4 b) { return RT_SELECT4(b, a, m); }
/// Half areas of three boxes given as extents (lanes x, y, z), in lanes 0-2: the extents are
/// transposed so that one x*y + y*z + z*x serves all three.
inline F4 half_areas3(F4 a, F4 b, F4 c) {
  F4 x = make4(a[0], b[0], c[0], 0.0f), y = make4(a[1], b[1], c[1], 0.0f), z = make4(a[2], b[2], c[2], 0.0f);
  return x * y + y * z + z * x;
}

}  // namespace simd4
}  // namespace clrt
