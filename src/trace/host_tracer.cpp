#include "host_tracer.h"

#include <algorithm>
#include <cmath>
#include <functional>
#include <map>
#include <mutex>

#include "core/error.h"
#include "core/timer.h"
#include "traverse.h"
#include "walk.h"

namespace clrt {

namespace {

/// One query through either precision's traversal; Ns is rt_float or rt_double's view type.
template <typename View>
struct Query;

#define CLRT_QUERY(NS, REAL)                                                                \
  template <>                                                                               \
  struct Query<NS::RtSceneView> {                                                           \
    using HitR = NS::RtHitR;                                                                \
    template <int any, typename R>                                                          \
    static int run(const SceneBuffers& s, const NS::RtSceneView& v, const R& r, HitR& h) {  \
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
    template <int any, typename R> /* any: a constant, so the walk is specialised per query kind */     \
    static int run(const SceneBuffers& s, const NS::RtWideView& v, const R& r, HitR& h) {                \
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
    case Precision::dual: {
      auto v = s.view<rt_double::RtSceneView>();
      if (!s.ofw_rows.empty()) v.ofw_rows = s.ofw_rows.data();  // the instances' double matrices
      return f(v);
    }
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
  if (Query<View>::template run<0, RtRay>(s, v, ray, h)) {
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

template <typename View, typename R>
ExactHit exact_one(const SceneBuffers& s, const View& v, const R& ray) {
  typename Query<View>::HitR h;
  ExactHit out;
  if (Query<View>::template run<0, R>(s, v, ray, h)) out = {double(h.t), double(h.u), double(h.v), h.instance_id, h.prim_id};
  return out;
}

template <typename View, typename R = RtRay>
bool occluded_one(const SceneBuffers& s, const View& v, const R& ray) {
  typename Query<View>::HitR h;
  return Query<View>::template run<1, R>(s, v, ray, h) != 0;
}

/// The view a masked batch walks: the scene's masks even when all are ones, so a ray whose
/// mask is 0 sees nothing. Each ray then sets ray_mask (mask_of).
template <typename View>
View masked_view(View v, const SceneBuffers& s, const RayMasks& masks) {
  if (masks.given() && !s.masks.empty()) v.masks = s.masks.data();
  v.ray_mask = masks.all;
  return v;
}

uint32_t mask_of(const RayMasks& masks, size_t i) { return masks.per_ray ? masks.per_ray[i] : masks.all; }

/// Runs f(view, i) for rays [0, n) on the library's threads in the traversal a precision and
/// layout select, each ray's view carrying its mask.
template <typename F>
void each_ray(Precision p, Layout layout, const SceneBuffers& s, int threads, size_t n, const RayMasks& masks, F&& f) {
  parallel_for(n, threads, [&](size_t b, size_t e) {
    with_view(p, layout, s, [&](const auto& view) {
      auto v = masked_view(view, s, masks);
      for (size_t i = b; i < e; ++i) {
        v.ray_mask = mask_of(masks, i);
        f(v, i);
      }
      return 0;
    });
  });
}

/// Ray i's all-hits query in either layout's float walk into l.
uint32_t all_one(const SceneBuffers& s, const rt_float::RtSceneView& v, const RtRay& r, rt_float::RtHitList* l) {
  return rt_float::rt_query_all(v, s.single, rt_float::rt_vec(r.o_x, r.o_y, r.o_z), rt_float::rt_vec(r.d_x, r.d_y, r.d_z),
                                r.tmin, r.tmax, l);
}
uint32_t all_one(const SceneBuffers& s, const rt_float::RtWideView& v, const RtRay& r, rt_float::RtHitList* l) {
  return rt_float::rt_wide_query_all(v, s.single, rt_float::rt_vec(r.o_x, r.o_y, r.o_z),
                                     rt_float::rt_vec(r.d_x, r.d_y, r.d_z), r.tmin, r.tmax, l);
}
uint32_t all_one(const SceneBuffers& s, const rt_quant::RtWideView& v, const RtRay& r, rt_float::RtHitList* l) {
  // rt_quant's list type is rt_float's record for record: one RtHit array either way
  rt_quant::RtHitList q{l->out, l->cap, l->count};
  uint32_t n = rt_quant::rt_wide_query_all(v, s.single, rt_quant::rt_vec(r.o_x, r.o_y, r.o_z),
                                           rt_quant::rt_vec(r.d_x, r.d_y, r.d_z), r.tmin, r.tmax, &q);
  l->count = q.count;
  return n;
}
template <typename View>
uint32_t all_one(const SceneBuffers&, const View&, const RtRay&, rt_float::RtHitList*) {
  throw Error("host tracer", "all-hits queries run in float (host), not in double or with plain methods");
}

/// Up to RT_PKW consecutive rays as one packet, specialised per query kind; kept out of line
/// (inlined into the batch loop the walk ran 8-14% slower on the dragon and mixed scenes).
template <int any>
__attribute__((noinline)) void packet_rays(const rt_float::RtWideView& v, int single, const RtRay* rays, uint32_t n,
                                           RtHit* hits, uint8_t* occ) {  // NOLINT: rays share v's mask
  rt_float::rt_pk_trace(v, single, rays, n, hits, occ, any);
}

/// Pixel blocks of a batch of image rows: kBlockW columns by kBlockH rows, RT_PKW rays.
constexpr size_t kBlockW = 4, kBlockH = RT_PKW / kBlockW;

/// A batch as packets on `threads` threads: of RT_PKW consecutive rays, or, for a batch of
/// image rows `row_width` wide (image_row_width), of kBlockW x kBlockH pixel blocks, gathered
/// and their answers put back in the batch's order (the rays past the last whole row go
/// consecutively). A lane's answer is its ray's whichever packet it rides in.
template <int any>
void packet_batch(const SceneBuffers& s, int threads, RaySpan rays, RtHit* hits, uint8_t* occ, const RayMasks& masks,
                  size_t row_width) {
  const auto v = masked_view(s.wide_view<rt_float::RtWideView>(), s, masks);
  const size_t n = rays.size();
  const size_t rows = row_width ? n / row_width : 0, in_rows = rows * row_width;
  const size_t block_cols = row_width ? (row_width + kBlockW - 1) / kBlockW : 0;
  const size_t blocks = block_cols * ((rows + kBlockH - 1) / kBlockH);
  parallel_for(blocks + (n - in_rows + RT_PKW - 1) / RT_PKW, threads, [&](size_t b, size_t e) {
    for (size_t g = b; g < e; ++g) {
      if (g >= blocks) {
        const size_t i = in_rows + (g - blocks) * RT_PKW;
        packet_rays<any>(v, s.single, &rays[i], uint32_t(std::min<size_t>(RT_PKW, n - i)), any ? nullptr : hits + i,
                         any ? occ + i : nullptr);
        continue;
      }
      const size_t x0 = (g % block_cols) * kBlockW, y0 = (g / block_cols) * kBlockH;
      RtRay lane_rays[RT_PKW];
      RtHit lane_hits[RT_PKW];
      uint8_t lane_occ[RT_PKW];
      size_t at[RT_PKW];
      uint32_t lanes = 0;
      for (size_t y = y0; y < std::min(y0 + kBlockH, rows); ++y)
        for (size_t x = x0; x < std::min(x0 + kBlockW, row_width); ++x, ++lanes) {
          at[lanes] = y * row_width + x;
          lane_rays[lanes] = rays[at[lanes]];
        }
      packet_rays<any>(v, s.single, lane_rays, lanes, any ? nullptr : lane_hits, any ? lane_occ : nullptr);
      for (uint32_t l = 0; l < lanes; ++l) {
        if (any)
          occ[at[l]] = lane_occ[l];
        else
          hits[at[l]] = lane_hits[l];
      }
    }
  });
}

}  // namespace

HostTracer::HostTracer(Precision precision, int threads, Layout layout, Packets packets)
    : precision_(precision),
      threads_(int(thread_count(threads))),
      layout_(precision == Precision::single ? layout : Layout::binary),
      packets_(packets) {}

bool HostTracer::use_packets(RaySpan rays, const RayMasks& masks) {
  const bool can = layout_ == Layout::wide && precision_ == Precision::single;
  row_width_ = 0;
  if (!choose_packets(packets_, rays, RT_PKW,
                      !can             ? "packets walk the wide layout in float"
                      : masks.per_ray ? "the rays have masks of their own: a packet's lanes share one"
                                      : nullptr,
                      walk_))
    return false;
  row_width_ = image_row_width(rays);
  if (row_width_)
    walk_ += ", in " + std::to_string(kBlockW) + "x" + std::to_string(kBlockH) + " pixel blocks of rows of " +
             std::to_string(row_width_) + " rays";
  return true;
}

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
  if (layout_ == Layout::wide && packets_ == Packets::on) layout += ", packets";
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

void HostTracer::closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks) {
  hits.resize(rays.size());  // before the clock: first touch of fresh pages is not tracing
  Timer timer;
  if (!scene_) throw Error("host tracer", "no scene set");
  if (use_packets(rays, masks)) {
    packet_batch<0>(*scene_, threads_, rays, hits.data(), nullptr, masks, row_width_);
    timings_ = {timer.ms(), 0, {}};
    return;
  }
  each_ray(precision_, layout_, *scene_, threads_, rays.size(), masks,
           [&](const auto& v, size_t i) { hits[i] = closest_one(*scene_, v, rays[i]); });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::closest_exact(RaySpan rays, std::vector<ExactHit>& hits) {
  if (!scene_) throw Error("host tracer", "no scene set");
  hits.resize(rays.size());
  Timer timer;
  each_ray(precision_, layout_, *scene_, threads_, rays.size(), {},
           [&](const auto& v, size_t i) { hits[i] = exact_one(*scene_, v, rays[i]); });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::closest_exact(const RtRayD* rays, size_t n, ExactHit* hits, const RayMasks& masks) {
  if (!scene_) throw Error("host tracer", "no scene set");
  Timer timer;
  each_ray(precision_, layout_, *scene_, threads_, n, masks,
           [&](const auto& v, size_t i) { hits[i] = exact_one(*scene_, v, rays[i]); });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::occluded_exact(const RtRayD* rays, size_t n, uint8_t* occ, const RayMasks& masks) {
  if (!scene_) throw Error("host tracer", "no scene set");
  Timer timer;
  each_ray(precision_, layout_, *scene_, threads_, n, masks,
           [&](const auto& v, size_t i) { occ[i] = occluded_one(*scene_, v, rays[i]) ? 1 : 0; });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::occluded(RaySpan rays, std::vector<uint8_t>& occ, const RayMasks& masks) {
  occ.resize(rays.size());
  Timer timer;
  if (!scene_) throw Error("host tracer", "no scene set");
  if (use_packets(rays, masks)) {
    packet_batch<1>(*scene_, threads_, rays, nullptr, occ.data(), masks, row_width_);
    timings_ = {timer.ms(), 0, {}};
    return;
  }
  each_ray(precision_, layout_, *scene_, threads_, rays.size(), masks,
           [&](const auto& v, size_t i) { occ[i] = occluded_one(*scene_, v, rays[i]) ? 1 : 0; });
  timings_ = {timer.ms(), 0, {}};
}

void HostTracer::all(RaySpan rays, size_t max_hits, bool lists, const RayMasks& masks, HitLists& out) {
  if (!scene_) throw Error("host tracer", "no scene set");
  if (precision_ != Precision::single) throw Error(name(), "all-hits queries run in float: use the host device");
  const size_t n = rays.size();
  out.counts.resize(n);
  walk_ = "single rays (all hits)";
  Timer timer;
  // Each chunk of rays keeps its lists apart; they are joined in ray order afterwards.
  std::mutex lock;
  std::map<size_t, std::vector<RtHit>> chunks;
  parallel_for(n, threads_, [&](size_t b, size_t e) {
    std::vector<RtHit> room(64), mine;
    with_view(precision_, layout_, *scene_, [&](const auto& view) {
      auto v = masked_view(view, *scene_, masks);
      for (size_t i = b; i < e; ++i) {
        v.ray_mask = mask_of(masks, i);
        rt_float::RtHitList l{room.data(), uint32_t(room.size()), 0};
        uint32_t count = all_one(*scene_, v, rays[i], &l);
        if (count > room.size()) {  // short of room: again with room for all, so twins drop out
          room.resize(count);
          l = {room.data(), count, 0};
          count = all_one(*scene_, v, rays[i], &l);
        }
        out.counts[i] = count;
        if (lists) mine.insert(mine.end(), room.begin(), room.begin() + std::min<size_t>(count, max_hits));
      }
      return 0;
    });
    if (lists) {
      std::lock_guard<std::mutex> g(lock);
      chunks[b] = std::move(mine);
    }
  });
  out.first.clear();
  out.hits.clear();
  if (lists) {
    size_t total = 0;
    for (const auto& c : chunks) total += c.second.size();
    out.hits.reserve(total);
    for (auto& c : chunks) out.hits.insert(out.hits.end(), c.second.begin(), c.second.end());
    out.first.resize(n + 1);
    out.first[0] = 0;
    for (size_t i = 0; i < n; ++i) out.first[i + 1] = out.first[i] + std::min<size_t>(out.counts[i], max_hits);
  }
  timings_ = {timer.ms(), 0, {}};
}

}  // namespace clrt
