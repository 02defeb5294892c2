#include "host_tracer.h"

#include <functional>

#include "core/error.h"
#include "core/timer.h"
#include "traverse.h"

namespace clrt {

namespace {

/// One query through either precision's traversal; Ns is rt_float or rt_double's view type.
template <typename View>
struct Query;

#define CLRT_QUERY(NS, REAL)                                                                \
  template <>                                                                               \
  struct Query<NS::RtSceneView> {                                                           \
    using HitR = NS::RtHitR;                                                                \
    template <int any>                                                                      \
    static int run(const SceneBuffers& s, const NS::RtSceneView& v, const RtRay& r, HitR& h) { \
      h = NS::rt_hit_init(REAL(r.tmax));                                                    \
      NS::RtVec o = NS::rt_vec(REAL(r.o_x), REAL(r.o_y), REAL(r.o_z));                      \
      NS::RtVec d = NS::rt_vec(REAL(r.d_x), REAL(r.d_y), REAL(r.d_z));                      \
      return s.single ? NS::rt_query_single(v, o, d, REAL(r.tmin), &h, any)                 \
                      : NS::rt_query_tlas(v, o, d, REAL(r.tmin), &h, any);                  \
    }                                                                                       \
  };
CLRT_QUERY(rt_float, float)
CLRT_QUERY(rt_double, double)
CLRT_QUERY(rt_plain_slab, float)
CLRT_QUERY(rt_plain_triangle, float)
CLRT_QUERY(rt_plain, float)
#undef CLRT_QUERY

#define CLRT_WIDE_QUERY(NS)                                                                              \
  template <>                                                                                            \
  struct Query<NS::RtWideView> {                                                                         \
    using HitR = NS::RtHitR;                                                                             \
    template <int any> /* a constant: the walk is inlined and specialised per query kind */             \
    static int run(const SceneBuffers& s, const NS::RtWideView& v, const RtRay& r, HitR& h) {            \
      h = NS::rt_hit_init(r.tmax);                                                                       \
      NS::RtVec o = NS::rt_vec(r.o_x, r.o_y, r.o_z);                                                     \
      NS::RtVec d = NS::rt_vec(r.d_x, r.d_y, r.d_z);                                                     \
      return s.single ? NS::rt_wide_query_single(v, o, d, r.tmin, &h, any)                              \
                      : NS::rt_wide_query_tlas(v, o, d, r.tmin, &h, any);                                \
    }                                                                                                    \
  };
CLRT_WIDE_QUERY(rt_float)
CLRT_WIDE_QUERY(rt_quant)
#undef CLRT_WIDE_QUERY

/// Calls f with the scene view of the traversal a precision and layout select.
template <typename F>
auto with_view(Precision p, Layout layout, const SceneBuffers& s, F&& f) {
  switch (p) {
    case Precision::single:
      if (layout == Layout::wide) return f(s.wide_view<rt_float::RtWideView>());
      if (layout == Layout::compressed) return f(s.wide_view<rt_quant::RtWideView>());
      return f(s.view<rt_float::RtSceneView>());
    case Precision::dual: return f(s.view<rt_double::RtSceneView>());
    case Precision::plain_slab: return f(s.view<rt_plain_slab::RtSceneView>());
    case Precision::plain_triangle: return f(s.view<rt_plain_triangle::RtSceneView>());
    case Precision::plain: break;
  }
  return f(s.view<rt_plain::RtSceneView>());
}

template <typename View>
RtHit closest_one(const SceneBuffers& s, const View& v, const RtRay& ray) {
  typename Query<View>::HitR h;
  RtHit out{};
  if (Query<View>::template run<0>(s, v, ray, h)) {
    out.t = float(h.t);
    out.u = float(h.u);
    out.v = float(h.v);
    out.instance_id = h.instance_id;
    out.prim_id = h.prim_id;
  } else {
    out.t = INFINITY;
    out.instance_id = out.prim_id = RT_INVALID;
  }
  out.steps = h.steps;
  out.tri_index = h.tri_index;
  out.instance_slot = h.instance_slot;
  return out;
}

template <typename View>
ExactHit exact_one(const SceneBuffers& s, const View& v, const RtRay& ray) {
  typename Query<View>::HitR h;
  ExactHit out;
  if (Query<View>::template run<0>(s, v, ray, h)) out = {double(h.t), double(h.u), double(h.v), h.instance_id, h.prim_id};
  return out;
}

template <typename View>
bool occluded_one(const SceneBuffers& s, const View& v, const RtRay& ray) {
  typename Query<View>::HitR h;
  return Query<View>::template run<1>(s, v, ray, h) != 0;
}

}  // namespace

HostTracer::HostTracer(Precision precision, int threads, Layout layout)
    : precision_(precision),
      threads_(int(thread_count(threads))),
      layout_(precision == Precision::single ? layout : Layout::binary) {}

std::string HostTracer::name() const {
  const char* kind = "host float";
  switch (precision_) {
    case Precision::single: break;
    case Precision::dual: kind = "host double"; break;
    case Precision::plain_slab: kind = "host float, plain slab"; break;
    case Precision::plain_triangle: kind = "host float, plain triangle"; break;
    case Precision::plain: kind = "host float, plain slab+triangle"; break;
  }
  std::string layout = layout_ == Layout::binary ? "" : std::string(", ") + layout_name(layout_);
  return std::string(kind) + layout + " (" + std::to_string(threads_) + (threads_ == 1 ? " thread)" : " threads)");
}

RtHit HostTracer::closest(const RtRay& ray) const {
  if (!scene_) throw Error("host tracer", "no scene set");
  return with_view(precision_, layout_, *scene_, [&](const auto& v) { return closest_one(*scene_, v, ray); });
}

bool HostTracer::occluded(const RtRay& ray) const {
  if (!scene_) throw Error("host tracer", "no scene set");
  return with_view(precision_, layout_, *scene_, [&](const auto& v) { return occluded_one(*scene_, v, ray); });
}

void HostTracer::closest(RaySpan rays, std::vector<RtHit>& hits) {
  hits.resize(rays.size());  // before the clock: first touch of fresh pages is not tracing
  Timer timer;
  if (!scene_) throw Error("host tracer", "no scene set");
  parallel_for(rays.size(), threads_, [&](size_t b, size_t e) {
    with_view(precision_, layout_, *scene_, [&](const auto& v) {
      for (size_t i = b; i < e; ++i) hits[i] = closest_one(*scene_, v, rays[i]);
      return 0;
    });
  });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::closest_exact(RaySpan rays, std::vector<ExactHit>& hits) {
  if (!scene_) throw Error("host tracer", "no scene set");
  hits.resize(rays.size());
  Timer timer;
  parallel_for(rays.size(), threads_, [&](size_t b, size_t e) {
    with_view(precision_, layout_, *scene_, [&](const auto& v) {
      for (size_t i = b; i < e; ++i) hits[i] = exact_one(*scene_, v, rays[i]);
      return 0;
    });
  });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::occluded(RaySpan rays, std::vector<uint8_t>& occ) {
  occ.resize(rays.size());
  Timer timer;
  if (!scene_) throw Error("host tracer", "no scene set");
  parallel_for(rays.size(), threads_, [&](size_t b, size_t e) {
    with_view(precision_, layout_, *scene_, [&](const auto& v) {
      for (size_t i = b; i < e; ++i) occ[i] = occluded_one(*scene_, v, rays[i]) ? 1 : 0;
      return 0;
    });
  });
  timings_ = {timer.ms(), 0, {}};
}

}  // namespace clrt
