#pragma once
/// The shared traversal (kernels/rt_trace.h) compiled by the host compiler twice: in single
/// precision (rt_float, the host tracer, bit-for-bit the kernels' arithmetic) and in double
/// precision (rt_double, the reference tracer of the error reports). The wide walk
/// (rt_trace_wide.h) is float only and lives in rt_float.
#include <cmath>
#include <limits>

#include "rt_types.h"

namespace clrt {
namespace rt_float {
#define RT_REAL float
#define RT_REAL_IS_FLOAT 1
#define RT_REAL_INF std::numeric_limits<float>::infinity()
#define RT_REAL_EPS (std::numeric_limits<float>::epsilon() * 0.5f)
#define RT_ABS std::fabs
#define RT_ISFINITE std::isfinite
#define RT_ISNAN std::isnan
#include "rt_trace.h"
#include "rt_trace_wide.h"
#include "rt_trace_packet.h"
#undef RT_REAL
#undef RT_REAL_IS_FLOAT
#undef RT_REAL_INF
#undef RT_REAL_EPS
}  // namespace rt_float

namespace rt_double {
#define RT_REAL double
#define RT_REAL_INF std::numeric_limits<double>::infinity()
#define RT_REAL_EPS (std::numeric_limits<double>::epsilon() * 0.5)
#include "rt_trace.h"
#undef RT_REAL
#undef RT_REAL_INF
#undef RT_REAL_EPS
}  // namespace rt_double

/// The wide walk over compressed nodes (RtQuantNode), with the float traversal it builds on.
namespace rt_quant {
#define RT_REAL float
#define RT_REAL_IS_FLOAT 1
#define RT_REAL_INF std::numeric_limits<float>::infinity()
#define RT_REAL_EPS (std::numeric_limits<float>::epsilon() * 0.5f)
#define RT_QUANT 1
#include "rt_trace.h"
#include "rt_trace_wide.h"
#undef RT_QUANT
#undef RT_REAL
#undef RT_REAL_IS_FLOAT
#undef RT_REAL_INF
#undef RT_REAL_EPS
}  // namespace rt_quant

/// The same float traversal with plain methods in place of robust ones (benchmark only):
/// rt_plain_slab has the plain slab test, rt_plain_triangle Moeller-Trumbore, rt_plain both.
#define RT_REAL float
#define RT_REAL_IS_FLOAT 1
#define RT_REAL_INF std::numeric_limits<float>::infinity()
#define RT_REAL_EPS (std::numeric_limits<float>::epsilon() * 0.5f)
namespace rt_plain_slab {
#define RT_PLAIN_SLAB 1
#include "rt_trace.h"
#undef RT_PLAIN_SLAB
}  // namespace rt_plain_slab

namespace rt_plain_triangle {
#define RT_PLAIN_TRIANGLE 1
#include "rt_trace.h"
#undef RT_PLAIN_TRIANGLE
}  // namespace rt_plain_triangle

namespace rt_plain {
#define RT_PLAIN_SLAB 1
#define RT_PLAIN_TRIANGLE 1
#include "rt_trace.h"
#undef RT_PLAIN_SLAB
#undef RT_PLAIN_TRIANGLE
}  // namespace rt_plain
#undef RT_REAL
#undef RT_REAL_IS_FLOAT
#undef RT_REAL_INF
#undef RT_REAL_EPS
#undef RT_ABS
#undef RT_ISFINITE
#undef RT_ISNAN
}  // namespace clrt
