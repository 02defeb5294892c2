/// Portability layer shared by the host compiler (C++17) and OpenCL C 1.2.
/// Every kernel header includes this first; it is the only place that tells the two apart.
#ifndef RT_COMMON_H
#define RT_COMMON_H

#if defined(__OPENCL_VERSION__) || defined(__OPENCL_C_VERSION__)
/* RT_DEVICE: compiled by an OpenCL C compiler (drivers define __OPENCL_VERSION__, a bare
   clang -cl-std=CL1.2 only __OPENCL_C_VERSION__). */
#define RT_DEVICE 1
#endif

#ifdef RT_DEVICE
#pragma OPENCL FP_CONTRACT OFF
#define RT_GLOBAL __global
#define RT_CONST __constant
#define RT_FN static inline
#define RT_HOT static inline
#define RT_AS_INT(x) as_int(x)
#define RT_AS_FLOAT(x) as_float(x)
#define RT_SQRTF(x) sqrt(x)
#define RT_POWF(x, y) pow(x, y)
#define RT_FLOORF(x) floor(x)
typedef uchar uchar_t;
#else
#include <cstdint>
#include <cmath>
#include <cstddef>
typedef unsigned int uint; /* same typedef as glibc's; OpenCL C has it built in */
#define RT_GLOBAL
#define RT_CONST
#define RT_FN static inline
/* The inner steps of the walks: always inlined on the host, as OpenCL compilers do anyway. */
#define RT_HOT static inline __attribute__((always_inline))
#include <cstring>
static inline int rt_as_int_(float f) { int i; std::memcpy(&i, &f, 4); return i; }
static inline float rt_as_float_(int i) { float f; std::memcpy(&f, &i, 4); return f; }
#define RT_AS_INT(x) rt_as_int_(x)
#define RT_AS_FLOAT(x) rt_as_float_(x)
#define RT_SQRTF(x) std::sqrt(float(x))
#define RT_POWF(x, y) std::pow(float(x), float(y))
#define RT_FLOORF(x) std::floor(float(x))
typedef unsigned char uchar_t;
#endif

/// Fixed traversal stack depth; the builders never make a tree deeper than this.
#define RT_MAX_DEPTH 64
/// Index meaning "none": a miss's instance and primitive ids.
#define RT_INVALID 0xFFFFFFFFu
/* Markers of the ordered walk (rt_trace.h): no node indices (see src/bvh/index_limits.h). */
#define RT_WALK_DONE 0xFFFFFFFFu
#define RT_WALK_POP 0xFFFFFFFEu

#endif
