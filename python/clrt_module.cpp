// The Python module clrt (pybind11) over the public C++ API, include/clrt/ and nothing else.
//
// Arrays come in as NumPy arrays (or anything np.asarray takes): real dtypes are converted to
// float32 (indices to uint32) unless they already are C-contiguous float32, which is read in
// place. Argument checks raise ValueError naming the argument; what goes wrong in the library
// doing the work (files, devices, OpenCL, a scene with changes not applied) raises clrt.Error.
// Tracing and rendering release the GIL after every NumPy access, under a per-scene
// readers-writer lock (traces share it, changes take it alone) and a per-device mutex (a
// clrt::Device serves one thread at a time).
#include <clrt/clrt.h>
#include <clrt/names.h>
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <pybind11/stl.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <functional>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>
#include <shared_mutex>
#include <string>
#include <thread>
#include <type_traits>
#include <vector>

namespace py = pybind11;
using namespace py::literals;

namespace {

static_assert(sizeof(clrt::Ray) == 8 * sizeof(float), "a ray record is 8 floats");

/// C-contiguous arrays of T, converted by NumPy when the input is not one.
template <typename T>
using CArray = py::array_t<T, py::array::c_style | py::array::forcecast>;

using Clock = std::chrono::steady_clock;

double ms_since(Clock::time_point start) {
  return std::chrono::duration<double, std::milli>(Clock::now() - start).count();
}

/// A scene and the lock that keeps changes away from traces that have released the GIL.
struct PyScene {
  explicit PyScene(clrt::Scene s) : scene(std::move(s)) {}
  clrt::Scene scene;
  std::shared_mutex mutex;
};

/// What the last trace through a device cost, in ms: the module's packing of the rays and the
/// clrt::Device call after it (with the tracer's own split), which writes the result arrays.
struct CallTimings {
  size_t rays = 0;
  double pack_ms = 0, call_ms = 0, kernel_ms = 0, transfer_ms = 0;
  std::string clock_note;  ///< clrt::TraceTimings::clock_note
};

/// A clrt::Device shared by every Python handle to the same spec and options, with a scratch
/// array for the packed rays. It grows to the largest batch and is kept (32 bytes a ray): fresh memory costs a page fault per 4 KiB, which measured more than
/// the packing itself.
struct DeviceBox {
  DeviceBox(const std::string& s, const clrt::DeviceOptions& options) : spec(s), device(s, options) {}
  std::string spec;
  clrt::Device device;
  std::mutex mutex;  ///< one thread at a time uses the device and the scratch arrays
  std::vector<clrt::Ray> rays;
  CallTimings last;
};

/// The Python-side clrt.Device: a handle on a cached DeviceBox.
struct PyDevice {
  std::shared_ptr<DeviceBox> box;
};

/// Built devices by (spec, threads, layout): building OpenCL programs is expensive, so every
/// call naming a device reuses one. Only touched with the GIL held; emptied at exit, while the
/// interpreter (and the OpenCL runtime) still run.
std::map<std::string, std::shared_ptr<DeviceBox>>& device_cache() {
  static auto* cache = new std::map<std::string, std::shared_ptr<DeviceBox>>();
  return *cache;
}

std::string type_name(py::handle obj) { return py::str(py::type::handle_of(obj).attr("__name__")); }

std::string shape_text(const py::array& a) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < a.ndim(); ++i) s += (i ? ", " : "") + std::to_string(a.shape(i));
  return s + (a.ndim() == 1 ? ",)" : ")");
}

/// obj as an array of real numbers (float, signed or unsigned integer dtype); anything else
/// (bool, complex, strings, objects) is a ValueError.
py::array real_input(py::handle obj, const std::string& what) {
  py::array a = py::array::ensure(obj);
  if (!a) throw py::value_error(what + ": expected an array of numbers, got " + type_name(obj));
  const char kind = a.dtype().kind();
  if (kind != 'f' && kind != 'i' && kind != 'u')
    throw py::value_error(what + ": expected real numbers, got dtype " + std::string(py::str(a.dtype())));
  return a;
}

/// a as a C-contiguous array of T: a itself when it is one, else NumPy's converted copy.
template <typename T>
CArray<T> convert(const py::array& a, const std::string& what) {
  CArray<T> out = CArray<T>::ensure(a);
  if (!out)
    throw py::value_error(what + ": cannot convert dtype " + std::string(py::str(a.dtype())) + " to " +
                          std::string(py::str(py::dtype::of<T>())));
  return out;
}

/// obj as C-contiguous float32: the caller's own array when it is one, else a converted copy.
CArray<float> float32_input(py::handle obj, const std::string& what) {
  return convert<float>(real_input(obj, what), what);
}

/// Checks a's shape against `shape`, where -1 takes any length; `shape_name` is how the
/// message writes it, e.g. "(N, 3)".
void check_shape(const py::array& a, const std::string& what, std::vector<py::ssize_t> shape,
                 const std::string& shape_name) {
  bool ok = a.ndim() == py::ssize_t(shape.size());
  for (size_t i = 0; ok && i < shape.size(); ++i) ok = shape[i] < 0 || a.shape(py::ssize_t(i)) == shape[i];
  if (!ok) throw py::value_error(what + ": expected shape " + shape_name + ", got " + shape_text(a));
}

/// Rows of `columns` floats that must all be finite.
void check_finite_rows(const CArray<float>& a, size_t columns, const std::string& what) {
  const float* p = a.data();
  const size_t n = size_t(a.size());
  for (size_t i = 0; i < n; ++i)
    if (!std::isfinite(p[i]))
      throw py::value_error(what + ": row " + std::to_string(i / columns) + " is not finite");
}

/// An (n, columns) float32 array of finite numbers; n = -1 takes any count.
CArray<float> finite_rows(py::handle obj, const std::string& what, py::ssize_t n, py::ssize_t columns,
                          const std::string& shape_name) {
  CArray<float> a = float32_input(obj, what);
  check_shape(a, what, {n, columns}, shape_name);
  check_finite_rows(a, size_t(columns), what);
  return a;
}

/// Triangle indices: an (F, 3) array of any integer dtype, each in [0, vertex_count).
std::vector<uint32_t> face_input(py::handle obj, size_t vertex_count) {
  py::array a = py::array::ensure(obj);
  if (!a) throw py::value_error("faces: expected an array of integers, got " + type_name(obj));
  const char kind = a.dtype().kind();
  if (kind != 'i' && kind != 'u')
    throw py::value_error("faces: expected integer indices, got dtype " + std::string(py::str(a.dtype())));
  check_shape(a, "faces", {-1, 3}, "(F, 3)");
  std::vector<uint32_t> out(size_t(a.size()));
  auto check = [&](auto index, size_t i) {
    if constexpr (std::is_signed_v<decltype(index)>) {
      if (index < 0)
        throw py::value_error("faces: index " + std::to_string(index) + " in row " + std::to_string(i / 3) +
                              " is negative");
    }
    if (uint64_t(index) >= vertex_count)
      throw py::value_error("faces: index " + std::to_string(index) + " in row " + std::to_string(i / 3) +
                            " is out of range for " + std::to_string(vertex_count) + " vertices");
    out[i] = uint32_t(index);
  };
  if (kind == 'u') {
    CArray<uint64_t> u = convert<uint64_t>(a, "faces");
    for (size_t i = 0; i < out.size(); ++i) check(u.data()[i], i);
  } else {
    CArray<int64_t> s = convert<int64_t>(a, "faces");
    for (size_t i = 0; i < out.size(); ++i) check(s.data()[i], i);
  }
  return out;
}

/// A 4x4 world_from_object matrix of finite numbers; None is the identity.
clrt::Matrix4 matrix_input(py::handle obj, const std::string& what) {
  if (obj.is_none()) return clrt::identity_matrix();
  CArray<double> a = convert<double>(real_input(obj, what), what);
  check_shape(a, what, {4, 4}, "(4, 4)");
  clrt::Matrix4 m;
  for (size_t i = 0; i < 16; ++i) {
    m[i] = a.data()[i];
    if (!std::isfinite(m[i])) throw py::value_error(what + ": not finite");
  }
  return m;
}

/// Three numbers (a point, direction or colour).
clrt::Double3 triple_input(py::handle obj, const std::string& what) {
  CArray<double> a = convert<double>(real_input(obj, what), what);
  check_shape(a, what, {3}, "(3,)");
  return {a.data()[0], a.data()[1], a.data()[2]};
}

/// An index argument (mesh, instance) as the API's uint32.
uint32_t index_input(int64_t value, const std::string& what) {
  if (value < 0 || value >= int64_t(clrt::kInvalidId))
    throw py::value_error(what + ": " + std::to_string(value) + " is not a valid index");
  return uint32_t(value);
}

/// A scalar in [low, high].
int64_t range_input(int64_t value, const std::string& what, int64_t low, int64_t high) {
  if (value < low || value > high)
    throw py::value_error(what + ": " + std::to_string(value) + " is not in [" + std::to_string(low) + ", " +
                          std::to_string(high) + "]");
  return value;
}

/// A name of clrt's vocabulary (include/clrt/names.h) parsed, its refusal a ValueError.
template <typename F>
auto name_input(F parse) {
  try {
    return parse();
  } catch (const clrt::Error& e) {
    throw py::value_error(e.what());
  }
}

std::optional<clrt::BuildQuality> quality_input(const std::optional<std::string>& q) {
  if (!q) return std::nullopt;
  return name_input([&] { return clrt::parse_quality(*q); });
}

std::string path_input(py::handle obj) {
  py::object p = py::module_::import("os").attr("fspath")(obj);
  if (!py::isinstance<py::str>(p)) throw py::value_error("path: expected a str path, got " + type_name(p));
  return p.cast<std::string>();
}

/// Runs f, turning the library's clrt::Error into ValueError: for calls whose only failure is
/// a bad argument value (a singular transform, a colour out of range, an index past the end).
template <typename F>
auto argument_call(F&& f) -> decltype(f()) {
  try {
    return f();
  } catch (const clrt::Error& e) {
    throw py::value_error(e.what());
  }
}

/// Locks the scene for a change, letting other threads run while it waits for traces to end.
std::unique_lock<std::shared_mutex> lock_for_change(PyScene& s) {
  std::unique_lock<std::shared_mutex> lock(s.mutex, std::try_to_lock);
  if (!lock.owns_lock()) {
    py::gil_scoped_release release;
    lock.lock();
  }
  return lock;
}

/// Locks the scene for reading (its counts, info), the same way.
std::shared_lock<std::shared_mutex> lock_for_reading(PyScene& s) {
  std::shared_lock<std::shared_mutex> lock(s.mutex, std::try_to_lock);
  if (!lock.owns_lock()) {
    py::gil_scoped_release release;
    lock.lock();
  }
  return lock;
}

/// A getter for a read-only property: get(scene) (a clrt::Scene member) under lock_for_reading.
template <typename Get>
auto reading(Get get) {
  return [get](PyScene& s) {
    auto lock = lock_for_reading(s);
    return std::invoke(get, s.scene);
  };
}

/// The cached device for a spec and options, built on first use.
std::shared_ptr<DeviceBox> cached_device(const std::string& spec, int threads,
                                         const std::optional<std::string>& layout,
                                         const std::string& packets = "auto") {
  name_input([&] { return clrt::parse_device_spec(spec); });
  if (threads < 0)
    throw py::value_error("threads: " + std::to_string(threads) + " is negative (0: all cores)");
  clrt::DeviceOptions options;
  options.threads = threads;
  if (layout && *layout != "auto") options.layout = name_input([&] { return clrt::parse_layout(*layout); });
  options.packets = name_input([&] { return clrt::parse_packets(packets); });
  const std::string key = spec + "|" + std::to_string(threads) + "|" +
                          (options.layout ? clrt::layout_name(*options.layout) : "") + "|" +
                          clrt::packets_name(options.packets);
  auto& cache = device_cache();
  auto it = cache.find(key);
  if (it != cache.end()) return it->second;
  auto box = std::make_shared<DeviceBox>(spec, options);
  cache.emplace(key, box);
  return box;
}

/// The device= argument: a spec string or a clrt.Device.
std::shared_ptr<DeviceBox> device_input(py::handle obj) {
  if (py::isinstance<PyDevice>(obj)) return obj.cast<PyDevice&>().box;
  if (py::isinstance<py::str>(obj)) return cached_device(obj.cast<std::string>(), 0, std::nullopt);
  throw py::value_error("device: expected a spec (host, host:double, auto, cl, cl:P:D) or a clrt.Device, got " +
                        type_name(obj));
}

/// Rays given as origins, directions and tmin, tmax (each a number or one per ray).
struct RayInput {
  CArray<float> origins, directions, tmin, tmax;
  size_t count = 0;
};

CArray<float> ray_bound_input(py::handle obj, const std::string& what, size_t count) {
  CArray<float> a = float32_input(obj, what);
  if (a.ndim() == 0 || (a.ndim() == 1 && size_t(a.shape(0)) == count)) return a;
  throw py::value_error(what + ": expected a number or shape (N,) with N = " + std::to_string(count) +
                        ", got " + shape_text(a));
}

RayInput ray_input(py::handle origins, py::handle directions, py::handle tmin, py::handle tmax) {
  RayInput r;
  r.origins = float32_input(origins, "origins");
  check_shape(r.origins, "origins", {-1, 3}, "(N, 3)");
  r.directions = float32_input(directions, "directions");
  check_shape(r.directions, "directions", {-1, 3}, "(N, 3)");
  r.count = size_t(r.origins.shape(0));
  if (size_t(r.directions.shape(0)) != r.count)
    throw py::value_error("directions: " + std::to_string(r.directions.shape(0)) + " rows for " +
                          std::to_string(r.count) + " origins");
  r.tmin = ray_bound_input(tmin, "tmin", r.count);
  r.tmax = ray_bound_input(tmax, "tmax", r.count);
  return r;
}

/// The 32-byte records the tracer reads (a copy that cannot be avoided), in the device's
/// scratch array. Large batches are packed by several threads: the copy is bound by memory
/// traffic, which one core does not saturate. Called without the GIL, the device locked.
const clrt::Ray* pack_rays(const RayInput& r, DeviceBox& box) {
  if (box.rays.size() < r.count) box.rays.resize(r.count);
  clrt::Ray* rays = box.rays.data();
  const float* o = r.origins.data();
  const float* d = r.directions.data();
  const float* lo = r.tmin.data();
  const float* hi = r.tmax.data();
  const size_t lo_step = r.tmin.ndim() ? 1 : 0, hi_step = r.tmax.ndim() ? 1 : 0;
  auto pack = [&](size_t begin, size_t end) {
    for (size_t i = begin; i < end; ++i) {
      clrt::Ray& ray = rays[i];
      ray.origin[0] = o[3 * i], ray.origin[1] = o[3 * i + 1], ray.origin[2] = o[3 * i + 2];
      ray.tmin = lo[i * lo_step];
      ray.direction[0] = d[3 * i], ray.direction[1] = d[3 * i + 1], ray.direction[2] = d[3 * i + 2];
      ray.tmax = hi[i * hi_step];
    }
  };
  // On the library's thread pool (no threads made per call), up to 4 for large batches.
  const int threads = r.count < (size_t(1) << 16) ? 1 : int(std::min(4u, std::max(1u, std::thread::hardware_concurrency())));
  clrt::parallel_for(r.count, threads, pack);
  return rays;
}

/// Ray records given whole: an (N, 8) array laid out as the ray file.
CArray<float> ray_record_input(py::handle obj) {
  CArray<float> a = float32_input(obj, "rays");
  check_shape(a, "rays", {-1, 8}, "(N, 8)");
  return a;
}

/// The clrt.Hits named tuple type, made at import (a reference kept for the module's life).
py::handle hits_type;

/// Where closest hits go: one (5, N) block of 32-bit words whose rows are the Hits arrays
/// (contiguous views; one allocation faults its pages in fewer, larger steps than five).
struct HitOutput {
  explicit HitOutput(size_t n) : count(n), block(std::vector<py::ssize_t>{5, py::ssize_t(n)}) {
    words = block.mutable_data();
  }
  size_t count;
  py::array_t<uint32_t> block;
  uint32_t* words;
  clrt::RayMasks masks;  ///< the batch's (their storage outlives the trace)

  /// Traces the records with `box`'s device, the hits written straight into the rows (the
  /// C++ call splits them as they come back: no unpacking pass here). Called without the GIL,
  /// the scene and device locked; `pack_ms` is the packing's share.
  void trace(PyScene& s, DeviceBox& box, const clrt::Ray* rays, double pack_ms) {
    clrt::HitArrays rows;
    rows.t = reinterpret_cast<float*>(words);
    rows.u = rows.t + count;
    rows.v = rows.u + count;
    rows.instance = words + 3 * count;
    rows.primitive = rows.instance + count;
    Clock::time_point start = Clock::now();
    box.device.closest(s.scene, rays, count, rows, masks);
    record(box, count, pack_ms, ms_since(start));
  }

  static void record(DeviceBox& box, size_t count, double pack_ms, double call_ms) {
    const clrt::TraceTimings t = box.device.timings();
    box.last = CallTimings{count, pack_ms, call_ms, t.kernel_ms, t.transfer_ms, t.clock_note};
  }

  /// Row r of the block as an array of T, a view that keeps the block alive.
  template <typename T>
  py::array_t<T> row(size_t r) const {
    return py::array_t<T>(py::ssize_t(count), reinterpret_cast<const T*>(words + r * count), block);
  }

  py::object result() const {
    return hits_type(row<float>(0), row<float>(1), row<float>(2), row<uint32_t>(3), row<uint32_t>(4));
  }
};

clrt::RayMasks mask_input(py::handle obj, size_t count, std::vector<uint32_t>& storage);
bool double_device(const DeviceBox& box);
std::vector<clrt::RayD> double_rays(py::handle origins, py::handle directions, py::handle tmin, py::handle tmax);
py::object double_intersect(PyScene& s, DeviceBox& box, const std::vector<clrt::RayD>& rays, const clrt::RayMasks& m);

py::object intersect(PyScene& s, py::handle origins, py::handle directions, py::handle tmin, py::handle tmax,
                     py::handle device, py::handle mask) {
  std::shared_ptr<DeviceBox> box = device_input(device);
  std::vector<uint32_t> mask_storage;
  if (double_device(*box)) {
    std::vector<clrt::RayD> rays = double_rays(origins, directions, tmin, tmax);
    return double_intersect(s, *box, rays, mask_input(mask, rays.size(), mask_storage));
  }
  RayInput in = ray_input(origins, directions, tmin, tmax);
  HitOutput out(in.count);
  out.masks = mask_input(mask, in.count, mask_storage);
  {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
    std::lock_guard<std::mutex> device_lock(box->mutex);
    const Clock::time_point start = Clock::now();
    const clrt::Ray* rays = pack_rays(in, *box);
    out.trace(s, *box, rays, ms_since(start));
  }
  return out.result();
}

py::object intersect_rays(PyScene& s, py::handle rays_obj, py::handle device, py::handle mask) {
  CArray<float> rays = ray_record_input(rays_obj);
  const auto* records = reinterpret_cast<const clrt::Ray*>(rays.data());
  std::shared_ptr<DeviceBox> box = device_input(device);
  HitOutput out(size_t(rays.shape(0)));
  std::vector<uint32_t> mask_storage;
  out.masks = mask_input(mask, out.count, mask_storage);
  {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
    std::lock_guard<std::mutex> device_lock(box->mutex);
    out.trace(s, *box, records, 0);
  }
  return out.result();
}

/// Any-hit queries into a bool array (NumPy's bool is one byte, 0 or 1, as Device::any writes).
py::array_t<bool> occluded_records(PyScene& s, DeviceBox& box, const RayInput* in, const clrt::Ray* records,
                                   size_t count, const clrt::RayMasks& masks) {
  static_assert(sizeof(bool) == sizeof(uint8_t), "one byte per flag");
  py::array_t<bool> out{py::ssize_t(count)};
  auto* flags = reinterpret_cast<uint8_t*>(out.mutable_data());
  {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
    std::lock_guard<std::mutex> device_lock(box.mutex);
    Clock::time_point start = Clock::now();
    if (in) records = pack_rays(*in, box);
    const double pack_ms = in ? ms_since(start) : 0;
    start = Clock::now();
    box.device.any(s.scene, records, count, flags, masks);
    HitOutput::record(box, count, pack_ms, ms_since(start));
  }
  return out;
}

/// The mask= argument: None (every ray has all bits), one integer for every ray, or one per
/// ray ((N,) integers in 0 .. 2**32 - 1); per-ray masks are kept in `storage`.
clrt::RayMasks mask_input(py::handle obj, size_t count, std::vector<uint32_t>& storage) {
  clrt::RayMasks m;
  if (obj.is_none()) return m;
  py::array a = py::array::ensure(obj);
  if (!a || (a.dtype().kind() != 'i' && a.dtype().kind() != 'u'))
    throw py::value_error("mask: expected an integer or (N,) integers, got " + type_name(obj));
  CArray<int64_t> v = convert<int64_t>(a, "mask");
  if (v.ndim() != 0 && !(v.ndim() == 1 && size_t(v.shape(0)) == count))
    throw py::value_error("mask: expected an integer or shape (N,) with N = " + std::to_string(count) + ", got " +
                          shape_text(v));
  const size_t n = v.ndim() ? count : 1;
  storage.resize(n);
  for (size_t i = 0; i < n; ++i) {
    if (v.data()[i] < 0 || v.data()[i] > int64_t(0xFFFFFFFFu))
      throw py::value_error("mask: " + std::to_string(v.data()[i]) + " is not in 0 .. 4294967295");
    storage[i] = uint32_t(v.data()[i]);
  }
  if (v.ndim())
    m.per_ray = storage.data();
  else
    m.all = storage[0];
  return m;
}

/// Whether the device walks rays in double ("host:double"): it then takes and gives float64.
bool double_device(const DeviceBox& box) { return box.spec == "host:double"; }

/// Rays as RayD records from float64 conversions of the arguments (for host:double).
std::vector<clrt::RayD> double_rays(py::handle origins, py::handle directions, py::handle tmin, py::handle tmax) {
  CArray<double> o = convert<double>(real_input(origins, "origins"), "origins");
  check_shape(o, "origins", {-1, 3}, "(N, 3)");
  CArray<double> d = convert<double>(real_input(directions, "directions"), "directions");
  check_shape(d, "directions", {-1, 3}, "(N, 3)");
  const size_t n = size_t(o.shape(0));
  if (size_t(d.shape(0)) != n)
    throw py::value_error("directions: " + std::to_string(d.shape(0)) + " rows for " + std::to_string(n) + " origins");
  auto bound = [&](py::handle obj, const char* what) {
    CArray<double> a = convert<double>(real_input(obj, what), what);
    if (!(a.ndim() == 0 || (a.ndim() == 1 && size_t(a.shape(0)) == n)))
      throw py::value_error(std::string(what) + ": expected a number or shape (N,) with N = " + std::to_string(n) +
                            ", got " + shape_text(a));
    return a;
  };
  CArray<double> lo = bound(tmin, "tmin"), hi = bound(tmax, "tmax");
  std::vector<clrt::RayD> rays(n);
  for (size_t i = 0; i < n; ++i) {
    for (int k = 0; k < 3; ++k) rays[i].origin[k] = o.data()[3 * i + k], rays[i].direction[k] = d.data()[3 * i + k];
    rays[i].tmin = lo.data()[lo.ndim() ? i : 0];
    rays[i].tmax = hi.data()[hi.ndim() ? i : 0];
  }
  return rays;
}

/// intersect() on host:double: float64 rays in, Hits with float64 t, u, v out.
py::object double_intersect(PyScene& s, DeviceBox& box, const std::vector<clrt::RayD>& rays, const clrt::RayMasks& m) {
  const size_t n = rays.size();
  py::array_t<double> t{py::ssize_t(n)}, u{py::ssize_t(n)}, v{py::ssize_t(n)};
  py::array_t<uint32_t> inst{py::ssize_t(n)}, prim{py::ssize_t(n)};
  std::vector<clrt::HitD> hits(n);
  {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
    std::lock_guard<std::mutex> device_lock(box.mutex);
    const Clock::time_point start = Clock::now();
    box.device.closest(s.scene, rays.data(), n, hits.data(), m);
    HitOutput::record(box, n, 0, ms_since(start));
  }
  for (size_t i = 0; i < n; ++i) {
    t.mutable_data()[i] = hits[i].t, u.mutable_data()[i] = hits[i].u, v.mutable_data()[i] = hits[i].v;
    inst.mutable_data()[i] = hits[i].instance, prim.mutable_data()[i] = hits[i].primitive;
  }
  return hits_type(t, u, v, inst, prim);
}

/// The clrt.AllHits named tuple type, made at import.
py::handle all_hits_type;

/// A query through the device without the GIL, the scene and device locked: the rays packed
/// into the device's records, then call(records), its timings recorded.
template <typename F>
void locked_query(PyScene& s, DeviceBox& box, const RayInput& in, F&& call) {
  py::gil_scoped_release release;
  std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
  std::lock_guard<std::mutex> device_lock(box.mutex);
  Clock::time_point start = Clock::now();
  const clrt::Ray* rays = pack_rays(in, box);
  const double pack_ms = ms_since(start);
  start = Clock::now();
  call(rays);
  HitOutput::record(box, in.count, pack_ms, ms_since(start));
}

/// Every hit of each ray as flat arrays sorted by ray, then t (Device::all).
py::object intersect_all(PyScene& s, py::handle origins, py::handle directions, py::handle tmin, py::handle tmax,
                         py::handle max_hits, py::handle device, py::handle mask) {
  RayInput in = ray_input(origins, directions, tmin, tmax);
  size_t cap = SIZE_MAX;
  if (!max_hits.is_none()) cap = size_t(range_input(max_hits.cast<int64_t>(), "max_hits", 0, int64_t(1) << 40));
  std::shared_ptr<DeviceBox> box = device_input(device);
  std::vector<uint32_t> mask_storage;
  const clrt::RayMasks m = mask_input(mask, in.count, mask_storage);
  clrt::AllHits all;
  locked_query(s, *box, in, [&](const clrt::Ray* rays) { box->device.all(s.scene, rays, in.count, all, cap, m); });
  const size_t n = all.hits.size();
  py::array_t<uint32_t> ray{py::ssize_t(n)}, inst{py::ssize_t(n)}, prim{py::ssize_t(n)};
  py::array_t<float> t{py::ssize_t(n)}, u{py::ssize_t(n)}, v{py::ssize_t(n)};
  for (size_t r = 0; r < in.count; ++r)
    for (uint64_t k = all.first[r]; k < all.first[r + 1]; ++k) ray.mutable_data()[k] = uint32_t(r);
  for (size_t k = 0; k < n; ++k) {
    const clrt::Hit& h = all.hits[k];
    t.mutable_data()[k] = h.t, u.mutable_data()[k] = h.u, v.mutable_data()[k] = h.v;
    inst.mutable_data()[k] = h.instance, prim.mutable_data()[k] = h.primitive;
  }
  return all_hits_type(ray, t, u, v, inst, prim);
}

/// Hits per ray (Device::count).
py::array_t<uint32_t> count_intersections(PyScene& s, py::handle origins, py::handle directions, py::handle tmin,
                                          py::handle tmax, py::handle device, py::handle mask) {
  RayInput in = ray_input(origins, directions, tmin, tmax);
  std::shared_ptr<DeviceBox> box = device_input(device);
  std::vector<uint32_t> mask_storage;
  const clrt::RayMasks m = mask_input(mask, in.count, mask_storage);
  py::array_t<uint32_t> out{py::ssize_t(in.count)};
  uint32_t* counts = out.mutable_data();
  locked_query(s, *box, in, [&](const clrt::Ray* rays) { box->device.count(s.scene, rays, in.count, counts, m); });
  return out;
}

/// Whether each point lies inside a closed mesh (Device::contains).
py::array_t<bool> contains(PyScene& s, py::handle points, py::handle device, py::handle mask) {
  CArray<float> p = float32_input(points, "points");
  check_shape(p, "points", {-1, 3}, "(N, 3)");
  const size_t n = size_t(p.shape(0));
  std::shared_ptr<DeviceBox> box = device_input(device);
  std::vector<uint32_t> mask_storage;
  const clrt::RayMasks m = mask_input(mask, n, mask_storage);
  py::array_t<bool> out{py::ssize_t(n)};
  auto* inside = reinterpret_cast<uint8_t*>(out.mutable_data());
  {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
    std::lock_guard<std::mutex> device_lock(box->mutex);
    const Clock::time_point start = Clock::now();
    box->device.contains(s.scene, p.data(), n, inside, m);
    HitOutput::record(*box, n, 0, ms_since(start));
  }
  return out;
}

py::array render(PyScene& s, int width, int height, int spp, int64_t seed, int depth, py::handle device,
                 bool srgb, py::handle tile, int64_t first_sample) {
  clrt::RenderOptions o;
  o.width = int(range_input(width, "width", 1, 16384));
  o.height = int(range_input(height, "height", 1, 16384));
  o.spp = int(range_input(spp, "spp", 1, 4096));
  o.seed = uint32_t(range_input(seed, "seed", 0, int64_t(std::numeric_limits<uint32_t>::max())));
  o.max_depth = int(range_input(depth, "depth", 0, 16));
  o.first_sample = int(range_input(first_sample, "first_sample", 0, int64_t(std::numeric_limits<int>::max()) - o.spp));
  if (!tile.is_none()) {
    CArray<int64_t> t = convert<int64_t>(real_input(tile, "tile"), "tile");
    check_shape(t, "tile", {4}, "(4,) = (x, y, width, height)");
    const int64_t* v = t.data();
    if (v[0] < 0 || v[1] < 0 || v[2] < 1 || v[3] < 1 || v[2] > o.width - v[0] || v[3] > o.height - v[1])
      throw py::value_error("tile: (" + std::to_string(v[0]) + ", " + std::to_string(v[1]) + ", " +
                            std::to_string(v[2]) + ", " + std::to_string(v[3]) +
                            ") is not a rectangle inside the " + std::to_string(o.width) + "x" +
                            std::to_string(o.height) + " image");
    o.tile = clrt::PixelRect{int(v[0]), int(v[1]), int(v[2]), int(v[3])};
  }
  const clrt::PixelRect r = o.region();
  std::shared_ptr<DeviceBox> box = device_input(device);
  const std::vector<py::ssize_t> shape{r.height, r.width, 3};
  py::array image = srgb ? py::array(py::array_t<uint8_t>(shape)) : py::array(py::array_t<float>(shape));
  void* pixels = image.mutable_data();
  {
    py::gil_scoped_release release;
    std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
    std::lock_guard<std::mutex> device_lock(box->mutex);
    if (srgb)
      box->device.render_srgb8(s.scene, o, static_cast<uint8_t*>(pixels));
    else
      box->device.render(s.scene, o, static_cast<float*>(pixels));
  }
  return image;
}

/// Adds a mesh from the caller's arrays; returns its index.
uint32_t add_mesh(clrt::Scene& scene, py::handle vertices, py::handle faces, py::handle normals,
                  py::handle uvs, const std::optional<std::string>& quality,
                  const std::optional<std::string>& texture, const std::optional<std::string>& name) {
  CArray<float> v = finite_rows(vertices, "vertices", -1, 3, "(V, 3)");
  const size_t vertex_count = size_t(v.shape(0));
  std::vector<uint32_t> f = face_input(faces, vertex_count);
  const std::string with_v = " with V = " + std::to_string(vertex_count);
  std::optional<CArray<float>> n, uv;
  if (!normals.is_none())
    n = finite_rows(normals, "normals", py::ssize_t(vertex_count), 3, "(V, 3)" + with_v);
  if (!uvs.is_none()) uv = finite_rows(uvs, "uvs", py::ssize_t(vertex_count), 2, "(V, 2)" + with_v);
  std::optional<clrt::BuildQuality> q = quality_input(quality);
  clrt::MeshArrays m;
  m.positions = v.data(), m.vertex_count = vertex_count;
  m.indices = f.data(), m.triangle_count = f.size() / 3;
  m.normals = n ? n->data() : nullptr;
  m.uvs = uv ? uv->data() : nullptr;
  m.texture = texture.value_or("");
  m.name = name.value_or("");
  return argument_call([&] { return scene.add_mesh(m, q); });
}

clrt::Material material_input(py::handle color, double mirror) {
  clrt::Material m;
  m.color = triple_input(color, "color");
  m.mirror = mirror;
  return m;
}

/// The transforms of from_arrays: None (one identity), one (4, 4) matrix or (K, 4, 4).
std::vector<clrt::Matrix4> transform_list(py::handle obj) {
  if (obj.is_none()) return {clrt::identity_matrix()};
  CArray<double> a = convert<double>(real_input(obj, "transforms"), "transforms");
  if (a.ndim() == 2) return {matrix_input(a, "transforms")};
  check_shape(a, "transforms", {-1, 4, 4}, "(4, 4) or (K, 4, 4)");
  std::vector<clrt::Matrix4> out(size_t(a.shape(0)));
  for (size_t k = 0; k < out.size(); ++k)
    for (size_t i = 0; i < 16; ++i) {
      out[k][i] = a.data()[16 * k + i];
      if (!std::isfinite(out[k][i]))
        throw py::value_error("transforms[" + std::to_string(k) + "]: not finite");
    }
  return out;
}

py::dict timings_dict(const clrt::FrameTimings& t) {
  return py::dict("tlas_ms"_a = t.tlas_ms, "refit_ms"_a = t.refit_ms, "rebuild_ms"_a = t.rebuild_ms,
                  "tlas_collapse_ms"_a = t.tlas_collapse_ms, "refits"_a = t.refits,
                  "rebuilds"_a = t.rebuilds);
}

py::dict info_dict(const clrt::SceneInfo& i) {
  py::list meshes;
  for (const clrt::MeshInfo& m : i.meshes)
    meshes.append(py::dict("name"_a = m.name, "file"_a = m.file, "triangles"_a = m.triangles,
                           "vertices"_a = m.vertices, "references"_a = m.references,
                           "quality"_a = clrt::quality_name(m.quality), "nodes"_a = m.nodes, "leaves"_a = m.leaves,
                           "max_leaf"_a = m.max_leaf, "depth"_a = m.depth, "sah_cost"_a = m.sah_cost,
                           "build_ms"_a = m.build_ms, "normals"_a = m.normals, "uvs"_a = m.uvs));
  py::dict memory;
  for (clrt::Layout l : {clrt::Layout::binary, clrt::Layout::wide, clrt::Layout::compressed})
    memory[clrt::layout_name(l)] = i.memory_bytes[size_t(l)];
  return py::dict(
      "path"_a = i.path, "meshes"_a = meshes, "instances"_a = i.instances, "lights"_a = i.lights,
      "cameras"_a = i.cameras, "unique_triangles"_a = i.unique_triangles,
      "instanced_triangles"_a = i.instanced_triangles, "tlas"_a = i.tlas, "tlas_nodes"_a = i.tlas_nodes,
      "tlas_leaves"_a = i.tlas_leaves, "tlas_max_leaf"_a = i.tlas_max_leaf, "tlas_depth"_a = i.tlas_depth,
      "tlas_sah_cost"_a = i.tlas_sah_cost, "tlas_build_ms"_a = i.tlas_build_ms,
      "blas_build_ms"_a = i.blas_build_ms, "memory_bytes"_a = memory, "node_bytes"_a = i.node_bytes,
      "triangle_bytes"_a = i.triangle_bytes, "tlas_bytes"_a = i.tlas_bytes,
      "instance_bytes"_a = i.instance_bytes, "kernel_variant"_a = i.kernel_variant, "shading"_a = i.shading,
      "load_note"_a = i.load_note);
}

py::dict device_info_dict(const clrt::DeviceInfo& d) {
  return py::dict("spec"_a = d.spec, "platform_name"_a = d.platform_name, "name"_a = d.name,
                  "type"_a = d.type, "version"_a = d.version, "c_version"_a = d.c_version,
                  "compute_units"_a = d.compute_units, "clock_mhz"_a = d.clock_mhz,
                  "global_mem"_a = d.global_mem, "max_alloc"_a = d.max_alloc, "local_mem"_a = d.local_mem,
                  "max_work_group"_a = d.max_work_group, "fp64"_a = d.fp64,
                  "correctly_rounded_div"_a = d.correctly_rounded_div, "unified_memory"_a = d.unified_memory,
                  "rank"_a = d.rank);
}

clrt::SceneOptions scene_options(const std::optional<std::string>& quality, int camera) {
  clrt::SceneOptions o;
  o.quality = quality_input(quality);
  if (camera < -1)
    throw py::value_error("camera: " + std::to_string(camera) + " is not -1 (the first) or a camera index");
  o.camera = camera;
  return o;
}

/// Applies the scene's changes with the GIL released (BVH builds take a while).
py::dict update(PyScene& s) {
  auto lock = lock_for_change(s);
  clrt::FrameTimings t;
  {
    py::gil_scoped_release release;
    t = s.scene.update();
  }
  return timings_dict(t);
}

const char* kModuleDoc = R"(clrt: an OpenCL ray tracer over instanced two-level BVHs.

    import numpy as np, clrt
    scene = clrt.Scene.load("assets/cache/bunny.obj")
    hits = scene.intersect(origins, directions)       # (N, 3) arrays each
    image = scene.render(320, 240, spp=4)             # (240, 320, 3) float32 linear RGB

Misses: t = +inf, u = v = 0, instance = primitive = clrt.INVALID_ID (4294967295, uint32).
Arrays: any real dtype (float, int); C-contiguous float32 is read in place, anything else is
converted to float32 first. Faces take any integer dtype. Bad arguments raise ValueError
naming the argument; failures of the library (files, devices, OpenCL, tracing a scene whose
changes update() has not applied) raise clrt.Error, a RuntimeError. Tracing and rendering
release the GIL. Devices ("host", "auto", "cl", "cl:P:D") are built once per spec and kept.)";

const char* kRayArgsDoc = R"(
origins, directions: (N, 3) arrays (directions need not be unit length; t is in their units).
tmin, tmax: numbers, or (N,) arrays, one per ray. NaN rays are allowed: they miss.
device: "host", "host:double", "auto", "cl", "cl:P:D" or a clrt.Device.
mask: None, an integer or (N,) integers: a ray sees an instance when its mask and the
instance's (Scene.set_mask) share a bit.)";

}  // namespace

PYBIND11_MODULE(clrt, m) {
  m.doc() = kModuleDoc;
  // Array arguments are taken as py::handle (anything np.asarray reads), which pybind11 would
  // print as "handle": each docstring starts with its own signature instead.
  py::options options;
  options.disable_function_signatures();
  py::register_exception<clrt::Error>(m, "Error", PyExc_RuntimeError);
  m.attr("Error").attr("__doc__") =
      "A failure of the clrt library; the message is one line naming the file or device.";
  m.attr("INVALID_ID") = clrt::kInvalidId;
  py::object namedtuple = py::module_::import("collections").attr("namedtuple");
  py::object hits =
      namedtuple("Hits", py::make_tuple("t", "u", "v", "instance", "primitive"), "module"_a = "clrt");
  hits.attr("__doc__") =
      "Closest hits, one array entry per ray: t (float32, +inf on a miss), u, v (float32 barycentrics "
      "of the hit point (1-u-v) v0 + u v1 + v v2; 0 on a miss), instance and primitive (uint32; "
      "clrt.INVALID_ID = 4294967295 on a miss).";
  m.attr("Hits") = hits;
  hits_type = hits.inc_ref();
  py::object all_hits = namedtuple("AllHits", py::make_tuple("ray", "t", "u", "v", "instance", "primitive"),
                                   "module"_a = "clrt");
  all_hits.attr("__doc__") =
      "Every hit of a batch of rays as flat arrays, one entry per hit, sorted by ray, then t: ray, instance, "
      "primitive (uint32) and t, u, v (float32).";
  m.attr("AllHits") = all_hits;
  all_hits_type = all_hits.inc_ref();

  py::class_<PyDevice>(m, "Device",
                       "Where rays are traced; devices with the same spec and options are one device.")
      .def(py::init([](const std::string& spec, int threads, const std::optional<std::string>& layout,
                       const std::string& packets) { return PyDevice{cached_device(spec, threads, layout, packets)}; }),
           "spec"_a = "auto", "threads"_a = 0, "layout"_a = py::none(), "packets"_a = "auto",
           "Device(spec='auto', threads=0, layout=None, packets='auto')\n\nspec: host, host:double (double "
           "precision: float64 rays and hits), auto, cl or cl:P:D; "
           "threads: host tracer threads (0: all cores); layout: binary, wide, compressed or auto (wide); "
           "packets: the host's packet walk, auto (for batches found coherent), on or off, the same hits in "
           "every mode. Built once per (spec, threads, layout, packets), then shared.")
      .def_property_readonly("spec", [](const PyDevice& d) { return d.box->spec; })
      .def_property_readonly("name", [](const PyDevice& d) { return d.box->device.name(); })
      .def_property_readonly("why", [](const PyDevice& d) { return d.box->device.why(); })
      .def_property_readonly("layout", [](const PyDevice& d) { return clrt::layout_name(d.box->device.layout()); })
      .def_property_readonly("walk", [](const PyDevice& d) { return d.box->device.walk(); })
      .def_property_readonly("kernel_variant",
                             [](const PyDevice& d) { return d.box->device.kernel_variant(); })
      .def_property_readonly("compile_ms", [](const PyDevice& d) { return d.box->device.compile_ms(); })
      .def(
          "prepare",
          [](PyDevice& d, PyScene& s) {
            py::gil_scoped_release release;
            std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
            std::lock_guard<std::mutex> device_lock(d.box->mutex);
            return d.box->device.prepare(s.scene);
          },
          "scene"_a,
          "prepare(scene) -> float\n\nGives the device the scene now (an OpenCL device builds its kernels "
          "and uploads it); returns the upload ms.")
      .def(
          "timings",
          [](const PyDevice& d) {
            const CallTimings& t = d.box->last;
            return py::dict("rays"_a = t.rays, "pack_ms"_a = t.pack_ms, "call_ms"_a = t.call_ms,
                            "kernel_ms"_a = t.kernel_ms, "transfer_ms"_a = t.transfer_ms,
                            "clock_note"_a = t.clock_note);
          },
          "timings() -> dict\n\nThe last trace through this device, in ms: pack_ms (rays into 32-byte "
          "records), call_ms (the C++ "
          "Device::closest or any call, which writes the Hits arrays), and the tracer's kernel_ms and "
          "transfer_ms within call_ms; clock_note is empty where kernel_ms is the device's own "
          "profiling time, else why the host clock timed the kernel.")
      .def("__repr__",
           [](const PyDevice& d) { return "clrt.Device('" + d.box->spec + "'): " + d.box->device.name(); });

  m.def(
      "devices",
      [] {
        py::list out;
        for (const clrt::DeviceInfo& d : clrt::list_devices()) out.append(device_info_dict(d));
        return out;
      },
      "devices() -> list[dict]\n\nEvery OpenCL device of every platform, as `clrt devices` lists them (a "
      "list of dicts; empty without OpenCL).");
  m.def("auto_device", &clrt::auto_device,
        "auto_device() -> tuple[str, str]\n\nWhat device 'auto' picks and why: (spec, reason).");
  m.def(
      "clear_device_cache", [] { device_cache().clear(); },
      "clear_device_cache()\n\nForgets the cached devices (their programs and uploaded scenes); Device "
      "handles still held keep theirs.");
  m.def(
      "_as_float32", [](py::handle a) { return float32_input(a, "array"); },
      "_as_float32(a) -> numpy.ndarray\n\nThe float32 array the module traces for `a` (the same memory when "
      "`a` is C-contiguous float32); for tests.");
  py::module_::import("atexit").attr("register")(py::cpp_function([] { device_cache().clear(); }));

  py::class_<PyScene>(
      m, "Scene",
      "A scene: meshes, instances, camera, lights and their BVHs. Loaded from a file it is built at "
      "once; built in memory (add_mesh, add_instance, ...) it is built by update(), which also "
      "applies later changes (set_transform, set_vertices, set_time).")
      .def(py::init([](const std::optional<std::string>& quality) {
             return std::make_unique<PyScene>(clrt::Scene(scene_options(quality, -1)));
           }),
           "quality"_a = py::none(),
           "Scene(quality=None)\n\nAn empty scene; quality (fast, medium, high) applies to every mesh's BVH.")
      .def_static(
          "load",
          [](py::handle path, const std::optional<std::string>& quality, int camera) {
            const std::string p = path_input(path);
            const clrt::SceneOptions o = scene_options(quality, camera);
            std::unique_ptr<PyScene> s;
            {
              py::gil_scoped_release release;
              s = std::make_unique<PyScene>(clrt::Scene::load(p, o));
            }
            return s;
          },
          "path"_a, "quality"_a = py::none(), "camera"_a = -1,
          "load(path, quality=None, camera=-1) -> Scene\n\nLoads and builds a scene file (.json), mesh "
          "(.obj), glTF (.gltf, .glb) or built scene (.clrt). quality: "
          "fast, medium or high for every mesh (None: the file's, else medium); camera: a glTF camera index.")
      .def_static(
          "from_arrays",
          [](py::handle vertices, py::handle faces, py::handle transforms, py::handle normals, py::handle uvs,
             const std::optional<std::string>& quality) {
            auto s = std::make_unique<PyScene>(clrt::Scene(scene_options(quality, -1)));
            const uint32_t mesh =
                add_mesh(s->scene, vertices, faces, normals, uvs, std::nullopt, std::nullopt, std::nullopt);
            for (const clrt::Matrix4& t : transform_list(transforms))
              argument_call([&] { return s->scene.add_instance(mesh, t); });
            update(*s);
            return s;
          },
          "vertices"_a, "faces"_a, "transforms"_a = py::none(), "normals"_a = py::none(),
          "uvs"_a = py::none(), "quality"_a = py::none(),
          "from_arrays(vertices, faces, transforms=None, normals=None, uvs=None, quality=None) -> Scene\n\n"
          "A built scene of one mesh, vertices (V, 3) and faces (F, 3), placed once per transform: None (the "
          "identity), a (4, 4) world_from_object matrix or (K, 4, 4). Like a bare .obj, it gets a camera "
          "framing "
          "its bounds and one point light.")
      .def(
          "add_mesh",
          [](PyScene& s, py::handle vertices, py::handle faces, py::handle normals, py::handle uvs,
             const std::optional<std::string>& quality, const std::optional<std::string>& texture,
             const std::optional<std::string>& name) {
            auto lock = lock_for_change(s);
            return add_mesh(s.scene, vertices, faces, normals, uvs, quality, texture, name);
          },
          "vertices"_a, "faces"_a, "normals"_a = py::none(), "uvs"_a = py::none(), "quality"_a = py::none(),
          "texture"_a = py::none(), "name"_a = py::none(),
          "add_mesh(vertices, faces, normals=None, uvs=None, quality=None, texture=None, name=None) -> "
          "int\n\n"
          "Adds a mesh and returns its index: vertices (V, 3), faces (F, 3) of indices in [0, V) (any "
          "integer dtype, "
          "counter-clockwise front), optional per-vertex normals (V, 3) and uvs (V, 2), a diffuse texture "
          "image path "
          "(needs uvs). Takes effect at update().")
      .def(
          "add_instance",
          [](PyScene& s, int64_t mesh, py::handle transform, py::handle color, double mirror, int64_t mask) {
            const uint32_t id = index_input(mesh, "mesh");
            const clrt::Matrix4 t = matrix_input(transform, "transform");
            const clrt::Material material = material_input(color, mirror);
            const auto m = uint32_t(range_input(mask, "mask", 0, int64_t(0xFFFFFFFFu)));
            auto lock = lock_for_change(s);
            return argument_call([&] { return s.scene.add_instance(id, t, material, m); });
          },
          "mesh"_a, "transform"_a = py::none(), "color"_a = py::make_tuple(0.8, 0.8, 0.8), "mirror"_a = 0.0,
          "mask"_a = int64_t(0xFFFFFFFFu),
          "add_instance(mesh, transform=None, color=(0.8, 0.8, 0.8), mirror=0.0, mask=0xFFFFFFFF) -> int\n\n"
          "mask: the instance's visibility mask (set_mask).\n"
          "Places a mesh with a (4, 4) world_from_object matrix (None: the identity; last row 0 0 0 1, "
          "invertible and "
          "well conditioned), linear RGB colour and mirror weight; returns the instance index hits report.")
      .def(
          "set_mask",
          [](PyScene& s, int64_t instance, int64_t mask) {
            const uint32_t id = index_input(instance, "instance");
            const auto m = uint32_t(range_input(mask, "mask", 0, int64_t(0xFFFFFFFFu)));
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_mask(id, m); });
          },
          "instance"_a, "mask"_a,
          "set_mask(instance, mask)\n\nAn instance's 32-bit visibility mask: a ray (mask= of the queries, all "
          "ones by default) sees it when the two share a bit. At once, no update() needed.")
      .def(
          "mask",
          [](PyScene& s, int64_t instance) {
            const uint32_t id = index_input(instance, "instance");
            auto lock = lock_for_reading(s);
            return argument_call([&] { return s.scene.mask(id); });
          },
          "instance"_a, "mask(instance) -> int\n\nAn instance's visibility mask.")
      .def(
          "set_transform",
          [](PyScene& s, int64_t instance, py::handle transform) {
            const uint32_t id = index_input(instance, "instance");
            const clrt::Matrix4 t = matrix_input(transform, "transform");
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_transform(id, t); });
          },
          "instance"_a, "transform"_a,
          "set_transform(instance, transform)\n\nSets an instance's (4, 4) world_from_object matrix from the "
          "next update() on.")
      .def(
          "set_vertices",
          [](PyScene& s, int64_t mesh, py::handle vertices) {
            const uint32_t id = index_input(mesh, "mesh");
            CArray<float> v = finite_rows(vertices, "vertices", -1, 3, "(V, 3)");
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_vertices(id, v.data(), size_t(v.shape(0))); });
          },
          "mesh"_a, "vertices"_a,
          "set_vertices(mesh, vertices)\n\nReplaces a mesh's vertex positions, (V, 3) with the mesh's V, "
          "from the next update() on (refit, or "
          "rebuilt when the BVH has degraded).")
      .def(
          "set_camera",
          [](PyScene& s, py::handle eye, py::handle target, py::handle up, double fov_y) {
            const clrt::Double3 e = triple_input(eye, "eye"), t = triple_input(target, "target"),
                                u = triple_input(up, "up");
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_camera(e, t, u, fov_y); });
          },
          "eye"_a, "target"_a, "up"_a, "fov_y"_a = 45.0,
          "set_camera(eye, target, up, fov_y=45.0)\n\nThe pinhole camera renders use (fov_y in degrees).")
      .def(
          "add_point_light",
          [](PyScene& s, py::handle position, py::handle intensity) {
            const clrt::Double3 p = triple_input(position, "position"),
                                i = triple_input(intensity, "intensity");
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.add_point_light(p, i); });
          },
          "position"_a, "intensity"_a,
          "add_point_light(position, intensity)\n\nA point light (intensity: linear RGB radiance at distance "
          "1, falling off as 1/d^2).")
      .def(
          "add_directional_light",
          [](PyScene& s, py::handle direction, py::handle intensity) {
            const clrt::Double3 d = triple_input(direction, "direction"),
                                i = triple_input(intensity, "intensity");
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.add_directional_light(d, i); });
          },
          "direction"_a, "intensity"_a,
          "add_directional_light(direction, intensity)\n\nA directional light shining towards `direction`.")
      .def(
          "set_sky",
          [](PyScene& s, py::handle top, py::handle bottom) {
            const clrt::Double3 t = triple_input(top, "top"), b = triple_input(bottom, "bottom");
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_sky(t, b); });
          },
          "top"_a, "bottom"_a,
          "set_sky(top, bottom)\n\nThe sky's linear RGB colours at the top and bottom of the view.")
      .def(
          "set_material",
          [](PyScene& s, int64_t instance, py::handle color, double mirror) {
            const uint32_t id = index_input(instance, "instance");
            const clrt::Material material = material_input(color, mirror);
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_material(id, material); });
          },
          "instance"_a, "color"_a, "mirror"_a = 0.0,
          "set_material(instance, color, mirror=0.0)\n\nAn instance's linear RGB colour and mirror weight. "
          "Like the camera, lights and sky it changes no BVH: a built scene takes it at once, without "
          "update().")
      .def(
          "set_time",
          [](PyScene& s, double seconds) {
            auto lock = lock_for_change(s);
            argument_call([&] { s.scene.set_time(seconds); });
          },
          "seconds"_a,
          "set_time(seconds)\n\nMoves the scene's own animation to t seconds at the next update().")
      .def("update", &update,
           "update() -> dict\n\nBuilds the scene (the first time) or applies the changes since the last "
           "update; returns its timings (ms).")
      .def_property_readonly("pending", reading(&clrt::Scene::pending),
                             "Whether there are changes update() has not applied yet.")
      .def_property_readonly("mesh_count", reading(&clrt::Scene::mesh_count))
      .def_property_readonly("instance_count", reading(&clrt::Scene::instance_count))
      .def_property_readonly("time", reading(&clrt::Scene::time), "The time of the last update (seconds).")
      .def_property_readonly("fps", reading(&clrt::Scene::fps))
      .def_property_readonly("animated", reading(&clrt::Scene::animated))
      .def(
          "info",
          [](PyScene& s) {
            auto lock = lock_for_reading(s);
            return info_dict(s.scene.info());
          },
          "info() -> dict\n\nCounts, build figures and memory of the built scene, as `clrt info` prints them "
          "(a dict).")
      .def(
          "save",
          [](PyScene& s, py::handle path) {
            const std::string p = path_input(path);
            auto lock = lock_for_reading(s);
            py::gil_scoped_release release;
            s.scene.save(p);
          },
          "path"_a, "save(path)\n\nWrites the built scene as a .clrt file (scene and BVHs), atomically.")
      .def(
          "camera_rays",
          [](PyScene& s, int width, int height) {
            range_input(width, "width", 1, 16384);
            range_input(height, "height", 1, 16384);
            std::vector<clrt::Ray> rays;
            {
              auto lock = lock_for_reading(s);
              py::gil_scoped_release release;
              rays = clrt::camera_rays(s.scene, width, height);
            }
            py::array_t<float> out({py::ssize_t(rays.size()), py::ssize_t(8)});
            std::memcpy(out.mutable_data(), rays.data(), rays.size() * sizeof(clrt::Ray));
            return out;
          },
          "width"_a, "height"_a,
          "camera_rays(width, height) -> numpy.ndarray\n\n"
          "The camera rays of `clrt rays --kind camera`, one through each pixel centre row by row from the "
          "top left, "
          "as (width * height, 8) float32 records (ox, oy, oz, tmin, dx, dy, dz, tmax) for intersect_rays.")
      .def("intersect", &intersect, "origins"_a, "directions"_a, "tmin"_a = 0.0f,
           "tmax"_a = std::numeric_limits<float>::infinity(), "device"_a = "auto", "mask"_a = py::none(),
           (std::string(
                "intersect(origins, directions, tmin=0.0, tmax=inf, device='auto', mask=None) -> Hits\n\n"
                "Closest hit of each ray: a clrt.Hits of arrays t, u, v (float32) and instance, primitive "
                "(uint32); a miss has t = +inf and both ids clrt.INVALID_ID. On device='host:double' the rays "
                "are read as float64 and t, u, v are float64.") +
            kRayArgsDoc)
               .c_str())
      .def("intersect_all", &intersect_all, "origins"_a, "directions"_a, "tmin"_a = 0.0f,
           "tmax"_a = std::numeric_limits<float>::infinity(), "max_hits"_a = py::none(), "device"_a = "auto",
           "mask"_a = py::none(),
           (std::string("intersect_all(origins, directions, tmin=0.0, tmax=inf, max_hits=None, device='auto', "
                        "mask=None) -> AllHits\n\n"
                        "Every hit of each ray with tmin < t < tmax: a clrt.AllHits of flat arrays ray, instance, "
                        "primitive (uint32) and t, u, v (float32), sorted by ray, then by t (then instance, then "
                        "primitive). A ray through an edge or vertex that triangles share hits each of them, at "
                        "one t. max_hits: keep each ray's nearest max_hits.") +
            kRayArgsDoc)
               .c_str())
      .def("count_intersections", &count_intersections, "origins"_a, "directions"_a, "tmin"_a = 0.0f,
           "tmax"_a = std::numeric_limits<float>::infinity(), "device"_a = "auto", "mask"_a = py::none(),
           (std::string("count_intersections(origins, directions, tmin=0.0, tmax=inf, device='auto', mask=None) "
                        "-> numpy.ndarray\n\n"
                        "How many hits each ray has with tmin < t < tmax (intersect_all's count): (N,) uint32.") +
            kRayArgsDoc)
               .c_str())
      .def("contains", &contains, "points"_a, "device"_a = "auto", "mask"_a = py::none(),
           "contains(points, device='auto', mask=None) -> numpy.ndarray\n\n"
           "Whether each point ((N, 3)) lies inside a closed mesh of the scene: (N,) bool. Per instance, the "
           "parity of the hits along 5 fixed directions and the majority of those votes, so a ray through an "
           "edge, a crack or a hole does not decide the answer. Points on a surface may go either way.")
      .def(
          "occluded",
          [](PyScene& s, py::handle origins, py::handle directions, py::handle tmin, py::handle tmax,
             py::handle device, py::handle mask) {
            std::shared_ptr<DeviceBox> box = device_input(device);
            std::vector<uint32_t> mask_storage;
            if (double_device(*box)) {
              std::vector<clrt::RayD> rays = double_rays(origins, directions, tmin, tmax);
              const clrt::RayMasks m = mask_input(mask, rays.size(), mask_storage);
              py::array_t<bool> out{py::ssize_t(rays.size())};
              auto* flags = reinterpret_cast<uint8_t*>(out.mutable_data());
              py::gil_scoped_release release;
              std::shared_lock<std::shared_mutex> scene_lock(s.mutex);
              std::lock_guard<std::mutex> device_lock(box->mutex);
              box->device.any(s.scene, rays.data(), rays.size(), flags, m);
              return out;
            }
            RayInput in = ray_input(origins, directions, tmin, tmax);
            return occluded_records(s, *box, &in, nullptr, in.count, mask_input(mask, in.count, mask_storage));
          },
          "origins"_a, "directions"_a, "tmin"_a = 0.0f, "tmax"_a = std::numeric_limits<float>::infinity(),
          "device"_a = "auto", "mask"_a = py::none(),
          (std::string("occluded(origins, directions, tmin=0.0, tmax=inf, device='auto', mask=None) -> numpy.ndarray\n\n"
                       "Whether each ray hits anything in [tmin, tmax]: an (N,) bool array.") +
           kRayArgsDoc)
              .c_str())
      .def(
          "intersect_rays", &intersect_rays, "rays"_a, "device"_a = "auto", "mask"_a = py::none(),
          "intersect_rays(rays, device='auto', mask=None) -> Hits\n\n"
          "intersect() for rays given as (N, 8) records (ox, oy, oz, tmin, dx, dy, dz, tmax), the ray file's "
          "layout "
          "(np.fromfile(path, np.float32).reshape(-1, 8)); C-contiguous float32 records are traced in place, "
          "without the packing intersect() does.")
      .def(
          "occluded_rays",
          [](PyScene& s, py::handle rays_obj, py::handle device, py::handle mask) {
            CArray<float> rays = ray_record_input(rays_obj);
            std::shared_ptr<DeviceBox> box = device_input(device);
            std::vector<uint32_t> mask_storage;
            const size_t n = size_t(rays.shape(0));
            return occluded_records(s, *box, nullptr, reinterpret_cast<const clrt::Ray*>(rays.data()), n,
                                    mask_input(mask, n, mask_storage));
          },
          "rays"_a, "device"_a = "auto", "mask"_a = py::none(),
          "occluded_rays(rays, device='auto', mask=None) -> numpy.ndarray\n\noccluded() for (N, 8) ray records, as "
          "intersect_rays.")
      .def("render", &render, "width"_a, "height"_a, "spp"_a = 1, "seed"_a = 1, "depth"_a = 3,
           "device"_a = "auto", "srgb"_a = false, "tile"_a = py::none(), "first_sample"_a = 0,
           "render(width, height, spp=1, seed=1, depth=3, device='auto', srgb=False, tile=None, first_sample=0) -> "
           "numpy.ndarray\n\n"
           "Renders the scene's camera view: an (H, W, 3) array, rows top to bottom, of linear RGB float32, "
           "or with "
           "srgb=True the 8-bit sRGB bytes of clrt render's PNG (uint8). spp: samples per pixel; seed: the "
           "jitter "
           "seed; depth: mirror bounces; tile: (x, y, width, height) renders only that part of the image, as "
           "clrt "
           "render --tile does (the result is that size); first_sample: the index of the first sample, so that "
           "renders of samples 0 .. N-1 one at a time, summed in order in float32 and times float32(1 / N), equal "
           "render(spp=N) bit for bit (a progressive view).");
}
