#include "embree_tracer.h"

#include <cmath>

#include "core/error.h"
#include "core/timer.h"
#include "host_tracer.h"

namespace clrt {

#ifndef CLRT_HAVE_EMBREE

bool embree_available() { return false; }

std::unique_ptr<Tracer> make_embree_tracer(const World&, int, bool, int) {
  throw Error("embree", "clrt was built without Embree (CMake did not find libembree-dev 3)");
}

#else

bool embree_available() { return true; }

std::unique_ptr<Tracer> make_embree_tracer(const World& world, int threads, bool high, int packet) {
  return std::make_unique<EmbreeTracer>(world, threads, high, packet);
}

namespace {

std::string error_name(RTCError code) {
  switch (code) {
    case RTC_ERROR_NONE:
      return "no error";
    case RTC_ERROR_INVALID_ARGUMENT:
      return "invalid argument";
    case RTC_ERROR_INVALID_OPERATION:
      return "invalid operation";
    case RTC_ERROR_OUT_OF_MEMORY:
      return "out of memory";
    case RTC_ERROR_UNSUPPORTED_CPU:
      return "unsupported CPU";
    case RTC_ERROR_CANCELLED:
      return "cancelled";
    default:
      return "unknown error";
  }
}

/// Embree's ray for a clrt ray: the direction is not normalised (Embree's t is in units of
/// it, as clrt's is), tnear = tmin, tfar = tmax. Invalid rays are passed as they are.
RTCRay embree_ray(const RtRay& r) {
  RTCRay e;
  e.org_x = r.o_x, e.org_y = r.o_y, e.org_z = r.o_z;
  e.tnear = r.tmin;
  e.dir_x = r.d_x, e.dir_y = r.d_y, e.dir_z = r.d_z;
  e.time = 0;
  e.tfar = r.tmax;
  e.mask = ~0u;
  e.id = 0;
  e.flags = 0;
  return e;
}

}  // namespace

EmbreeTracer::EmbreeTracer(const World& world, int threads, bool high, int packet)
    : threads_(int(thread_count(threads))), high_(high), packet_(packet) {
  if (packet != 1 && packet != 8 && packet != 16) throw Error("embree", "packets of 1, 8 or 16 rays, not " + std::to_string(packet));
  try {
    build(world);
  } catch (...) {
    release();
    throw;
  }
}

EmbreeTracer::~EmbreeTracer() { release(); }

void EmbreeTracer::release() {
  for (RTCScene& s : mesh_scenes_)
    if (s) rtcReleaseScene(s), s = nullptr;
  if (top_) rtcReleaseScene(top_), top_ = nullptr;
  if (device_) rtcReleaseDevice(device_), device_ = nullptr;
}

void EmbreeTracer::on_error(void* self, RTCError code, const char* message) {
  auto* t = static_cast<EmbreeTracer*>(self);
  std::lock_guard<std::mutex> lock(t->error_mutex_);
  if (t->error_.empty()) t->error_ = error_name(code) + (message ? std::string(": ") + message : "");
}

void EmbreeTracer::check(const char* what) {
  RTCError code = rtcGetDeviceError(device_);
  std::lock_guard<std::mutex> lock(error_mutex_);
  if (code == RTC_ERROR_NONE && error_.empty()) return;
  std::string message = error_.empty() ? error_name(code) : error_;
  error_.clear();
  throw Error("embree", std::string(what) + ": " + message);
}

void EmbreeTracer::copy_mesh(const Mesh& mesh, size_t m) {
  // Shared buffers must let Embree read every vertex with a 16-byte load, so the copy of
  // the positions carries one float of padding past the last vertex.
  std::vector<float>& v = vertices_[m];
  v.assign(3 * mesh.positions.size() + 1, 0.0f);
  for (size_t i = 0; i < mesh.positions.size(); ++i) {
    v[3 * i] = mesh.positions[i].x, v[3 * i + 1] = mesh.positions[i].y, v[3 * i + 2] = mesh.positions[i].z;
  }
  indices_[m] = mesh.indices;
}

RTCGeometry EmbreeTracer::new_geometry(RTCGeometryType type) {
  RTCGeometry g = rtcNewGeometry(device_, type);
  if (!g) {
    check("rtcNewGeometry");
    throw Error("embree", "rtcNewGeometry failed");
  }
  return g;
}

void EmbreeTracer::attach_mesh(RTCScene scene, const Mesh& mesh, size_t m) {
  RTCGeometry g = new_geometry(RTC_GEOMETRY_TYPE_TRIANGLE);
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_VERTEX, 0, RTC_FORMAT_FLOAT3, vertices_[m].data(), 0,
                             3 * sizeof(float), mesh.positions.size());
  rtcSetSharedGeometryBuffer(g, RTC_BUFFER_TYPE_INDEX, 0, RTC_FORMAT_UINT3, indices_[m].data(), 0,
                             3 * sizeof(uint32_t), mesh.triangle_count());
  rtcSetGeometryBuildQuality(g, high_ ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
  rtcCommitGeometry(g);
  rtcAttachGeometryByID(scene, g, 0);
  rtcReleaseGeometry(g);
  check(("mesh " + mesh.name).c_str());
}

void EmbreeTracer::build(const World& world) {
  device_ = rtcNewDevice(nullptr);
  if (!device_) throw Error("embree", "rtcNewDevice: " + error_name(rtcGetDeviceError(nullptr)));
  rtcSetDeviceErrorFunction(device_, &EmbreeTracer::on_error, this);
  top_ = rtcNewScene(device_);
  check("rtcNewScene");
  // the top scene holds the triangles of a single-instance world
  rtcSetSceneBuildQuality(top_, high_ && world.buffers().single ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
  const SceneDesc& scene = world.scene();
  size_t mesh_count = world.buffers().single ? 1 : scene.meshes.size();
  vertices_.resize(mesh_count);
  indices_.resize(mesh_count);
  for (size_t m = 0; m < mesh_count; ++m) copy_mesh(scene.meshes[m], m);
  if (world.buffers().single) {
    Timer timer;
    attach_mesh(top_, scene.meshes[0], 0);
    rtcCommitScene(top_);
    blas_build_ms_ = timer.ms();
    check("rtcCommitScene");
    return;
  }
  Timer timer;
  mesh_scenes_.assign(scene.meshes.size(), nullptr);
  for (size_t m = 0; m < scene.meshes.size(); ++m) {
    if (scene.meshes[m].triangle_count() == 0) continue;
    mesh_scenes_[m] = rtcNewScene(device_);
    check("rtcNewScene");
    rtcSetSceneBuildQuality(mesh_scenes_[m], high_ ? RTC_BUILD_QUALITY_HIGH : RTC_BUILD_QUALITY_MEDIUM);
    attach_mesh(mesh_scenes_[m], scene.meshes[m], m);
    rtcCommitScene(mesh_scenes_[m]);
    check(("rtcCommitScene for mesh " + scene.meshes[m].name).c_str());
  }
  blas_build_ms_ = timer.ms();
  timer.reset();
  for (size_t i = 0; i < scene.instances.size(); ++i) {
    RTCScene blas = mesh_scenes_[scene.instances[i].mesh];
    if (!blas) continue;  // an instance of an empty mesh can never be hit
    float xfm[12];
    const Mat4& m = world.world_from_object(i);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) xfm[4 * r + c] = float(m(r, c));
    RTCGeometry g = new_geometry(RTC_GEOMETRY_TYPE_INSTANCE);
    rtcSetGeometryInstancedScene(g, blas);
    rtcSetGeometryTransform(g, 0, RTC_FORMAT_FLOAT3X4_ROW_MAJOR, xfm);
    rtcCommitGeometry(g);
    rtcAttachGeometryByID(top_, g, unsigned(i));
    rtcReleaseGeometry(g);
  }
  check("instances");
  rtcCommitScene(top_);
  tlas_build_ms_ = timer.ms();
  check("rtcCommitScene for the instances");
}

std::string EmbreeTracer::name() const {
  return std::string("embree ") + RTC_VERSION_STRING + (high_ ? " high" : "") +
         (packet_ > 1 ? ", packets of " + std::to_string(packet_) : std::string()) + " (" + std::to_string(threads_) +
         (threads_ == 1 ? " thread)" : " threads)");
}

namespace {

/// Embree's packet types and calls by width.
template <int K>
struct Packet;
template <>
struct Packet<8> {
  using RayHit = RTCRayHit8;
  using Ray = RTCRay8;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect8(valid, s, c, r); }
  static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded8(valid, s, c, r); }
};
template <>
struct Packet<16> {
  using RayHit = RTCRayHit16;
  using Ray = RTCRay16;
  static void intersect(const int* valid, RTCScene s, RTCIntersectContext* c, RayHit* r) { rtcIntersect16(valid, s, c, r); }
  static void occluded(const int* valid, RTCScene s, RTCIntersectContext* c, Ray* r) { rtcOccluded16(valid, s, c, r); }
};

/// Lane l of a packet's ray fields from a clrt ray (as embree_ray does for one ray).
template <typename R>
void put_lane(R& r, int l, const RtRay& ray) {
  r.org_x[l] = ray.o_x, r.org_y[l] = ray.o_y, r.org_z[l] = ray.o_z, r.tnear[l] = ray.tmin;
  r.dir_x[l] = ray.d_x, r.dir_y[l] = ray.d_y, r.dir_z[l] = ray.d_z, r.time[l] = 0;
  r.tfar[l] = ray.tmax, r.mask[l] = ~0u, r.id[l] = unsigned(l), r.flags[l] = 0;
}

/// Fills a packet with rays [first, min(first + K, e)) and its valid mask; the lanes past the
/// end repeat the first ray, masked off. Returns the number of rays in it.
template <int K, typename R>
int fill_packet(R& r, int (&valid)[K], RaySpan rays, size_t first, size_t e) {
  const int n = int(std::min<size_t>(K, e - first));
  for (int l = 0; l < K; ++l) {
    valid[l] = l < n ? -1 : 0;
    put_lane(r, l, rays[first + size_t(l < n ? l : 0)]);
  }
  return n;
}

}  // namespace

template <int K>
void EmbreeTracer::closest_packets(RaySpan rays, size_t b, size_t e, std::vector<RtHit>& hits) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  context.flags = RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (size_t first = b; first < e; first += K) {
    alignas(64) typename Packet<K>::RayHit rh;
    alignas(64) int valid[K];
    const int n = fill_packet<K>(rh.ray, valid, rays, first, e);
    for (int l = 0; l < K; ++l) rh.hit.geomID[l] = rh.hit.instID[0][l] = RTC_INVALID_GEOMETRY_ID;
    Packet<K>::intersect(valid, top_, &context, &rh);
    for (int l = 0; l < n; ++l) {
      RtHit& h = hits[first + size_t(l)];
      h = RtHit{};
      if (rh.hit.geomID[l] == RTC_INVALID_GEOMETRY_ID) {
        h.t = INFINITY;
        h.instance_id = h.prim_id = RT_INVALID;
        continue;
      }
      h.t = rh.ray.tfar[l], h.u = rh.hit.u[l], h.v = rh.hit.v[l];
      h.instance_id = rh.hit.instID[0][l] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0][l] : rh.hit.geomID[l];
      h.prim_id = rh.hit.primID[l];
    }
  }
}

template <int K>
void EmbreeTracer::occluded_packets(RaySpan rays, size_t b, size_t e, std::vector<uint8_t>& occ) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  // Embree 3.13.5's coherent 16-wide occlusion walk never returned on the mixed scene's shadow
  // rays (rtcOccluded16 spinning; the 8-wide one and rtcIntersect16 return): 16-wide occlusion
  // goes without the coherent flag.
  context.flags = K == 16 ? RTC_INTERSECT_CONTEXT_FLAG_INCOHERENT : RTC_INTERSECT_CONTEXT_FLAG_COHERENT;
  for (size_t first = b; first < e; first += K) {
    alignas(64) typename Packet<K>::Ray r;
    alignas(64) int valid[K];
    const int n = fill_packet<K>(r, valid, rays, first, e);
    Packet<K>::occluded(valid, top_, &context, &r);
    for (int l = 0; l < n; ++l) occ[first + size_t(l)] = valid[l] && r.tfar[l] == -INFINITY ? 1 : 0;
  }
}

RtHit EmbreeTracer::closest(const RtRay& ray) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRayHit rh;
  rh.ray = embree_ray(ray);
  rh.hit.geomID = RTC_INVALID_GEOMETRY_ID;
  rh.hit.instID[0] = RTC_INVALID_GEOMETRY_ID;
  rtcIntersect1(top_, &context, &rh);
  RtHit h{};
  if (rh.hit.geomID == RTC_INVALID_GEOMETRY_ID) {
    h.t = INFINITY;
    h.instance_id = h.prim_id = RT_INVALID;
    return h;
  }
  h.t = rh.ray.tfar;
  h.u = rh.hit.u;
  h.v = rh.hit.v;
  // Instanced: instID[0] is the instance geometry's ID, the instance index; single: the
  // triangles sit in the top scene as geometry 0.
  h.instance_id = rh.hit.instID[0] != RTC_INVALID_GEOMETRY_ID ? rh.hit.instID[0] : rh.hit.geomID;
  h.prim_id = rh.hit.primID;
  return h;
}

bool EmbreeTracer::occluded(const RtRay& ray) const {
  RTCIntersectContext context;
  rtcInitIntersectContext(&context);
  RTCRay r = embree_ray(ray);
  rtcOccluded1(top_, &context, &r);
  return r.tfar == -INFINITY;
}

void EmbreeTracer::closest(RaySpan rays, std::vector<RtHit>& hits, const RayMasks& masks) {
  if (masks.given()) throw Error(name(), "ray masks are not supported by the Embree peer");
  Timer timer;
  hits.resize(rays.size());
  parallel_for(rays.size(), threads_, [&](size_t b, size_t e) {
    if (packet_ == 8) return closest_packets<8>(rays, b, e, hits);
    if (packet_ == 16) return closest_packets<16>(rays, b, e, hits);
    for (size_t i = b; i < e; ++i) hits[i] = closest(rays[i]);
  });
  timings_ = {timer.ms(), 0, {}};
}

void EmbreeTracer::occluded(RaySpan rays, std::vector<uint8_t>& occ, const RayMasks& masks) {
  if (masks.given()) throw Error(name(), "ray masks are not supported by the Embree peer");
  Timer timer;
  occ.resize(rays.size());
  parallel_for(rays.size(), threads_, [&](size_t b, size_t e) {
    if (packet_ == 8) return occluded_packets<8>(rays, b, e, occ);
    if (packet_ == 16) return occluded_packets<16>(rays, b, e, occ);
    for (size_t i = b; i < e; ++i) occ[i] = occluded(rays[i]) ? 1 : 0;
  });
  timings_ = {timer.ms(), 0, {}};
}

#endif

}  // namespace clrt
