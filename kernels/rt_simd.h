/// The one SIMD layer of the project: 4- and 8-lane float/int vectors written once for the
/// host compiler (GCC/Clang vector extensions, `__attribute__((vector_size(N)))`) and for
/// OpenCL C 1.2 (its built-in float4/float8). Both give element-wise + - * /, comparisons
/// that return -1 (true) / 0 (false) per lane, and bitwise ops on the int vectors; this file
/// adds what they spell differently: splats, selection, stores to private arrays and the
/// lane bit mask. Min/max are written as selections so that NaN handling is the same on
/// both sides (IEEE comparisons, never fmin/fmax).
#ifndef RT_SIMD_H
#define RT_SIMD_H
#include "rt_common.h"

#ifdef RT_DEVICE
typedef float4 rt_float4;
typedef int4 rt_int4;
typedef float8 rt_float8;
typedef int8 rt_int8;
RT_FN rt_float4 rt_splat4(float x) { return (float4)(x); }
RT_FN rt_float8 rt_splat8(float x) { return (float8)(x); }
/// Eight bytes as eight floats.
RT_FN rt_float8 rt_bytes8(RT_GLOBAL const uchar_t* p) { return convert_float8(vload8(0, p)); }
RT_FN rt_float4 rt_set4(float a, float b, float c, float d) { return (float4)(a, b, c, d); }
RT_FN rt_float8 rt_set8(float a, float b, float c, float d, float e, float f, float g, float h) {
  return (float8)(a, b, c, d, e, f, g, h);
}
RT_FN int4 rt_iset4(int a, int b, int c, int d) { return (int4)(a, b, c, d); }
RT_FN int4 rt_isplat4(int x) { return (int4)(x); }
/// m ? b : a per lane (m a comparison result); select() tests each lane's sign bit.
#define RT_SELECT4(a, b, m) select((a), (b), (m))
#define RT_SELECT8(a, b, m) select((a), (b), (m))
#define RT_STORE4(v, p) vstore4((v), 0, (p))
#define RT_STORE8(v, p) vstore8((v), 0, (p))
/// Bit i set where lane i of a comparison result is true.
RT_FN uint rt_bits4(int4 m) {
  int4 b = m & (int4)(1, 2, 4, 8);
  int2 c = b.lo | b.hi;
  return (uint)(c.x | c.y);
}
RT_FN uint rt_bits8(int8 m) {
  int8 b = m & (int8)(1, 2, 4, 8, 16, 32, 64, 128);
  int4 c = b.lo | b.hi;
  int2 d = c.lo | c.hi;
  return (uint)(d.x | d.y);
}
/// Index of the lowest set bit of x != 0 (OpenCL C 1.2 has clz, ctz came in 2.0).
RT_FN uint rt_ctz(uint x) { return 31u - clz(x & (0u - x)); }
RT_FN uint rt_popcount(uint x) { return popcount(x); }
RT_FN int8 rt_isplat8(int x) { return (int8)(x); }
RT_FN int8 rt_iset8(int a, int b, int c, int d, int e, int f, int g, int h) { return (int8)(a, b, c, d, e, f, g, h); }
/// The lanes in reverse order.
RT_FN int8 rt_reverse8(int8 v) { return shuffle(v, (uint8)(7, 6, 5, 4, 3, 2, 1, 0)); }
/// Eight 32-bit words of a node as an int vector.
RT_FN int8 rt_load8u(RT_GLOBAL const uint* p) { return as_int8(vload8(0, p)); }
/// Eight floats of a private array.
RT_FN float8 rt_load8f(const float* p) { return vload8(0, p); }
/// Sixteen lanes, for packets of sixteen rays.
typedef float16 rt_float16;
typedef int16 rt_int16;
RT_FN float16 rt_splat16(float x) { return (float16)(x); }
RT_FN int16 rt_isplat16(int x) { return (int16)(x); }
RT_FN int16 rt_iset16(int a, int b, int c, int d, int e, int f, int g, int h, int i, int j, int k, int l, int m,
                      int n, int o, int p) {
  return (int16)(a, b, c, d, e, f, g, h, i, j, k, l, m, n, o, p);
}
RT_FN float16 rt_load16f(const float* p) { return vload16(0, p); }
RT_FN uint rt_bits16(int16 m) { return rt_bits8(m.lo) | (rt_bits8(m.hi) << 8); }
#define RT_SELECT16(a, b, m) select((a), (b), (m))
#define RT_STORE16(v, p) vstore16((v), 0, (p))
#define RT_STORE8I(v, p) vstore8((v), 0, (p))
#else
#if defined(__SSE__)
#include <immintrin.h>
#endif
typedef float rt_float4 __attribute__((vector_size(16)));
typedef int rt_int4 __attribute__((vector_size(16)));
typedef float rt_float8 __attribute__((vector_size(32)));
typedef int rt_int8 __attribute__((vector_size(32)));
RT_FN rt_float4 rt_splat4(float x) { return rt_float4{x, x, x, x}; }
RT_FN rt_float8 rt_splat8(float x) { return rt_float8{x, x, x, x, x, x, x, x}; }
typedef unsigned char rt_uchar8 __attribute__((vector_size(8)));
RT_FN rt_float8 rt_bytes8(const uchar_t* p) {
  rt_uchar8 v;
  std::memcpy(&v, p, 8);
  return __builtin_convertvector(v, rt_float8);
}
RT_FN rt_float4 rt_set4(float a, float b, float c, float d) { return rt_float4{a, b, c, d}; }
RT_FN rt_float8 rt_set8(float a, float b, float c, float d, float e, float f, float g, float h) {
  return rt_float8{a, b, c, d, e, f, g, h};
}
RT_FN rt_int4 rt_iset4(int a, int b, int c, int d) { return rt_int4{a, b, c, d}; }
RT_FN rt_int4 rt_isplat4(int x) { return rt_int4{x, x, x, x}; }
/// Unaligned loads and stores of four lanes (host only: the kernels read vector fields).
RT_FN rt_float4 rt_load4(const float* p) {
  rt_float4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RT_FN rt_int4 rt_load4i(const int* p) {
  rt_int4 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
#define RT_SELECT4(a, b, m) ((m) ? (b) : (a))
#define RT_SELECT8(a, b, m) ((m) ? (b) : (a))
#define RT_STORE4(v, p) std::memcpy((p), &(v), 16)
#define RT_STORE8(v, p) std::memcpy((p), &(v), 32)
RT_FN uint rt_bits4(rt_int4 m) {
#if defined(__SSE__)
  return uint(_mm_movemask_ps(reinterpret_cast<__m128>(m)));
#else
  uint b = 0;
  for (int i = 0; i < 4; ++i) b |= (m[i] < 0 ? 1u : 0u) << i;
  return b;
#endif
}
RT_FN uint rt_bits8(rt_int8 m) {
#if defined(__AVX__)
  return uint(_mm256_movemask_ps(reinterpret_cast<__m256>(m)));
#else
  uint b = 0;
  for (int i = 0; i < 8; ++i) b |= (m[i] < 0 ? 1u : 0u) << i;
  return b;
#endif
}
RT_FN uint rt_ctz(uint x) { return uint(__builtin_ctz(x)); }
RT_FN uint rt_popcount(uint x) { return uint(__builtin_popcount(x)); }
RT_FN rt_int8 rt_isplat8(int x) { return rt_int8{x, x, x, x, x, x, x, x}; }
RT_FN rt_int8 rt_iset8(int a, int b, int c, int d, int e, int f, int g, int h) {
  return rt_int8{a, b, c, d, e, f, g, h};
}
RT_FN rt_int8 rt_reverse8(rt_int8 v) {
#if defined(__clang__)
  return __builtin_shufflevector(v, v, 7, 6, 5, 4, 3, 2, 1, 0);
#else
  return __builtin_shuffle(v, rt_int8{7, 6, 5, 4, 3, 2, 1, 0});
#endif
}
RT_FN rt_int8 rt_load8u(const uint* p) {
  rt_int8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RT_FN rt_float8 rt_load8f(const float* p) {
  rt_float8 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
/// Sixteen lanes, for packets of sixteen rays.
typedef float rt_float16 __attribute__((vector_size(64)));
typedef int rt_int16 __attribute__((vector_size(64)));
RT_FN rt_float16 rt_splat16(float x) { return rt_float16{x, x, x, x, x, x, x, x, x, x, x, x, x, x, x, x}; }
RT_FN rt_int16 rt_isplat16(int x) { return rt_int16{x, x, x, x, x, x, x, x, x, x, x, x, x, x, x, x}; }
RT_FN rt_int16 rt_iset16(int a, int b, int c, int d, int e, int f, int g, int h, int i, int j, int k, int l, int m,
                         int n, int o, int p) {
  return rt_int16{a, b, c, d, e, f, g, h, i, j, k, l, m, n, o, p};
}
RT_FN rt_float16 rt_load16f(const float* p) {
  rt_float16 v;
  std::memcpy(&v, p, sizeof v);
  return v;
}
RT_FN uint rt_bits16(rt_int16 m) {
#if defined(__AVX512F__)
  return uint(_mm512_cmplt_epi32_mask(reinterpret_cast<__m512i>(m), _mm512_setzero_si512()));
#else
  uint b = 0;
  for (int i = 0; i < 16; ++i) b |= (m[i] < 0 ? 1u : 0u) << i;
  return b;
#endif
}
#define RT_SELECT16(a, b, m) ((m) ? (b) : (a))
#define RT_STORE16(v, p) std::memcpy((p), &(v), 64)
#define RT_STORE8I(v, p) std::memcpy((p), &(v), 32)
#endif

#endif
