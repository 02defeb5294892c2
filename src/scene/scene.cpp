#include "scene.h"

#include "json_parse.h"
#include "core/build_quality.h"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <cmath>
#include <cstdio>
#include <map>
#include <set>
#include <unordered_set>

#include "core/error.h"
#include "core/file_util.h"
#include "gltf.h"

namespace clrt {

using nlohmann::json;

void KeyTrack::sample(double t, double* out) const {
  const size_t n = times.size(), w = size_t(width);
  size_t k = size_t(std::upper_bound(times.begin(), times.end(), t) - times.begin());
  if (k == 0 || k == n || step) {
    const double* v = &values[w * (k == 0 ? 0 : k - 1)];
    std::copy(v, v + w, out);
    return;
  }
  const double* a = &values[w * (k - 1)];
  const double* b = &values[w * k];
  double s = (t - times[k - 1]) / (times[k] - times[k - 1]);
  if (width != 4) {
    for (size_t i = 0; i < w; ++i) out[i] = a[i] + s * (b[i] - a[i]);
    return;
  }
  // Slerp on the shorter arc; nearly parallel quaternions interpolate linearly (then normalised
  // by Mat4::quaternion).
  double d = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
  double sign = d < 0 ? -1 : 1;
  d = std::fabs(d);
  double wa = 1 - s, wb = s;
  if (d < 0.9995) {
    double theta = std::acos(std::min(1.0, d)), sn = std::sin(theta);
    wa = std::sin((1 - s) * theta) / sn, wb = std::sin(s * theta) / sn;
  }
  for (size_t i = 0; i < 4; ++i) out[i] = wa * a[i] + sign * wb * b[i];
}

Mat4 NodeTransform::at(double t) const {
  if (!animated) return fixed;
  Vec3d tr = translation, sc = scale;
  std::array<double, 4> q = rotation;
  const std::array<KeyTrack, 3>& k = *keys;
  if (!k[0].empty()) k[0].sample(t, &tr.x);
  if (!k[1].empty()) k[1].sample(t, q.data());
  if (!k[2].empty()) k[2].sample(t, &sc.x);
  return Mat4::translate(tr) * Mat4::quaternion(q[0], q[1], q[2], q[3]) * Mat4::scale(sc);
}

Mat4 Instance::world_from_object_at(double t) const {
  if (node_chain) {
    Mat4 m;
    for (const NodeTransform& n : *node_chain) m = m * n.at(t);
    return m;
  }
  if (!motion.active()) return world_from_object;
  double tt = t + motion.phase;
  Mat4 spin = Mat4::rotate(motion.spin_axis, motion.spin_deg_per_s * tt);
  double h = std::fabs(std::sin(M_PI * tt / motion.period));
  return Mat4::translate(motion.bounce * h) * world_from_object * spin;
}

size_t SceneDesc::instanced_triangle_count() const {
  size_t n = 0;
  for (const Instance& i : instances) n += meshes[i.mesh].triangle_count();
  return n;
}

size_t SceneDesc::unique_triangle_count() const {
  size_t n = 0;
  for (const Mesh& m : meshes) n += m.triangle_count();
  return n;
}

bool SceneDesc::animated() const {
  for (const Instance& i : instances)
    if (i.motion.active() || i.node_chain) return true;
  for (const std::string& p : frame_patterns)
    if (!p.empty()) return true;
  return false;
}

Aabb SceneDesc::world_bounds() const {
  // Each mesh's bounds once, not once per instance (10,000 instances of one mesh).
  std::vector<Aabb> mesh_bounds(meshes.size());
  std::vector<bool> known(meshes.size(), false);
  Aabb b;
  for (const Instance& i : instances) {
    if (!known[i.mesh]) mesh_bounds[i.mesh] = meshes[i.mesh].bounds(), known[i.mesh] = true;
    b.grow(i.world_from_object.transform_box(mesh_bounds[i.mesh]));
  }
  return b;
}

void check_transform(const Mat4& m, const std::string& where) {
  for (double v : m.m)
    if (!std::isfinite(v)) throw Error(where, "transform has a non-finite entry");
  if (m(3, 0) != 0 || m(3, 1) != 0 || m(3, 2) != 0 || m(3, 3) != 1)
    throw Error(where, "matrix last row must be 0 0 0 1");
  double c = m.condition();
  if (!(c <= kMaxCondition)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", c);
    throw Error(where, std::string("transform is singular or nearly so (condition number ") +
                           (std::isfinite(c) ? buf : "inf") + ", limit 1e7)");
  }
  double sc = m.shape_condition();
  if (!(sc <= kMaxShapeCondition)) {
    char buf[64];
    std::snprintf(buf, sizeof buf, "%.3g", sc);
    throw Error(where, std::string("transform squashes a direction across the object axes too far (shape condition ") +
                           buf + ", limit 1e4)");
  }
  auto fits_float = [](const Mat4& a) {
    for (double v : a.m)
      if (!(std::fabs(v) <= FLT_MAX)) return false;
    return true;
  };
  if (!fits_float(m) || !fits_float(m.inverse()))
    throw Error(where, "transform or its inverse has entries too large for single precision");
}

namespace {
[[noreturn]] void fail_key(const std::string& file, const std::string& key, const std::string& what) {
  throw Error(file, key + ": " + what);
}
bool finite3(const Vec3d& v) { return std::isfinite(v.x) && std::isfinite(v.y) && std::isfinite(v.z); }
}  // namespace

void check_rgb(const Vec3d& v, const std::string& file, const std::string& key) {
  if (!finite3(v)) fail_key(file, key, "must contain only finite numbers");
  if (v.x < 0 || v.y < 0 || v.z < 0) fail_key(file, key, "must not be negative");
}

void check_mirror(double mirror, const std::string& file, const std::string& key) {
  if (!(mirror >= 0 && mirror <= 1)) fail_key(file, key, "must be in 0..1");
}

uint32_t parse_mask_value(const std::string* text, const double* number, const std::string& where) {
  if (text) return parse_mask(*text, where);
  if (!number || !(*number >= 0 && *number <= 4294967295.0) || *number != std::floor(*number))
    throw Error(where, "a mask must be an integer in 0..4294967295 or a hex string such as \"0xff\"");
  return uint32_t(*number);
}

void check_camera(const Camera& c, const std::string& file) {
  if (!finite3(c.eye) || !finite3(c.target) || !finite3(c.up) || !std::isfinite(c.fov_y))
    fail_key(file, "camera", "must contain only finite numbers");
  if (!(c.fov_y > 0 && c.fov_y < 180)) fail_key(file, "camera", "fov_y must be in (0, 180)");
  Vec3d fwd = c.target - c.eye;
  if (!(length(fwd) > 0) || !(length(cross(fwd, c.up)) > 0))
    fail_key(file, "camera", "eye, target and up must span a view (eye != target, up not along the view)");
}

void check_light(const Light& l, const std::string& file, const std::string& key) {
  if (!finite3(l.position) || !finite3(l.direction)) fail_key(file, key, "must contain only finite numbers");
  if (l.type == Light::Type::directional && !(length(l.direction) > 0))
    fail_key(file, key, "direction must be non-zero");
  check_rgb(l.intensity, file, key + ".intensity");
}

void check_motion(const Motion& m, const std::string& file, const std::string& key) {
  if (!finite3(m.spin_axis) || !std::isfinite(m.spin_deg_per_s) || !finite3(m.bounce) ||
      !std::isfinite(m.period) || !std::isfinite(m.phase))
    fail_key(file, key, "must contain only finite numbers");
  if (!(length(m.spin_axis) > 0)) fail_key(file, key, "spin axis must be non-zero");
  if (!(m.period > 0)) fail_key(file, key, "period must be positive");
}

void check_fps(double fps, const std::string& file) {
  if (!std::isfinite(fps)) fail_key(file, "fps", "must be finite");
  if (!(fps > 0)) throw Error(file, "fps must be positive");
}

Camera frame_bounds(const Aabb& b) {
  Camera c;
  Vec3d center{b.center()}, ext{b.extent()};
  double radius = 0.5 * length(ext);
  if (!(radius > 0)) radius = 1;
  c.target = center;
  c.fov_y = 45;
  double dist = radius / std::sin(c.fov_y * 0.5 * M_PI / 180.0);
  c.eye = center + Vec3d{0.0, 0.35, 1.0} * (dist / length(Vec3d{0.0, 0.35, 1.0}));
  return c;
}

Light default_light(const Aabb& b) {
  Light light;
  Vec3d c{b.center()};
  double r = b.empty() ? 1.0 : length(Vec3d{b.extent()});
  light.position = c + Vec3d{0.6, 1.0, 0.8} * r;
  return light;
}

namespace {

/// Typed access to one JSON object with its location in the file for messages.
class Reader {
 public:
  Reader(const json& j, std::string file, std::string where)
      : j_(j), file_(std::move(file)), where_(std::move(where)) {
    if (!j_.is_object()) fail(where_.empty() ? "the top level must be an object" : "must be an object");
  }
  [[noreturn]] void fail(const std::string& what) const {
    throw Error(file_, (where_.empty() ? std::string() : where_ + ": ") + what);
  }
  std::string key(const std::string& k) const { return where_.empty() ? k : where_ + "." + k; }
  void allow(std::initializer_list<const char*> keys) const {
    std::set<std::string> ok(keys.begin(), keys.end());
    for (auto it = j_.begin(); it != j_.end(); ++it)
      if (!ok.count(it.key())) fail("unknown key '" + it.key() + "'");
  }
  bool has(const char* k) const { return j_.contains(k); }
  const json& raw(const char* k) const { return j_.at(k); }
  double number(const char* k) const {
    const json& v = j_.at(k);
    if (!v.is_number()) Reader::fail_at(file_, key(k), "must be a number");
    double d = v.get<double>();
    if (!std::isfinite(d)) Reader::fail_at(file_, key(k), "must be finite");
    return d;
  }
  double number(const char* k, double dflt) const { return has(k) ? number(k) : dflt; }
  std::string string(const char* k) const {
    const json& v = j_.at(k);
    if (!v.is_string()) fail_at(file_, key(k), "must be a string");
    return v.get<std::string>();
  }
  std::vector<double> numbers(const char* k, size_t n) const {
    const json& v = j_.at(k);
    if (!v.is_array() || v.size() != n)
      fail_at(file_, key(k), "must be an array of " + std::to_string(n) + " numbers");
    std::vector<double> out;
    for (const json& e : v) {
      if (!e.is_number()) fail_at(file_, key(k), "must contain only numbers");
      double d = e.get<double>();
      if (!std::isfinite(d)) fail_at(file_, key(k), "must contain only finite numbers");
      out.push_back(d);
    }
    return out;
  }
  Vec3d vec3(const char* k) const {
    auto v = numbers(k, 3);
    return {v[0], v[1], v[2]};
  }
  Vec3d vec3(const char* k, Vec3d dflt) const { return has(k) ? vec3(k) : dflt; }
  /// An RGB triple (colour, intensity): three non-negative numbers.
  Vec3d rgb(const char* k, Vec3d dflt) const {
    Vec3d v = vec3(k, dflt);
    check_rgb(v, file_, key(k));
    return v;
  }
  const json& array(const char* k) const {
    const json& v = j_.at(k);
    if (!v.is_array()) fail_at(file_, key(k), "must be an array");
    return v;
  }
  [[noreturn]] static void fail_at(const std::string& file, const std::string& k, const std::string& what) {
    throw Error(file, k + ": " + what);
  }
  const std::string& file() const { return file_; }

 private:
  const json& j_;
  std::string file_, where_;
};

Mat4 parse_transform(const Reader& r) {
  Mat4 m;
  if (r.has("matrix")) {
    if (r.has("translate") || r.has("rotate") || r.has("scale"))
      r.fail("give either 'matrix' or 'translate'/'rotate'/'scale', not both");
    auto v = r.numbers("matrix", 16);
    for (int i = 0; i < 16; ++i) m.m[i] = v[i];
  } else {
    Vec3d t = r.vec3("translate", {0, 0, 0});
    Mat4 rot;
    if (r.has("rotate")) {
      auto v = r.numbers("rotate", 4);
      Vec3d axis{v[0], v[1], v[2]};
      if (!(length(axis) > 0)) Reader::fail_at(r.file(), r.key("rotate"), "axis must be non-zero");
      rot = Mat4::rotate(axis, v[3]);
    }
    Vec3d s{1, 1, 1};
    if (r.has("scale")) {
      const json& sj = r.raw("scale");
      if (sj.is_number()) {
        double k = r.number("scale");
        s = {k, k, k};
      } else {
        s = r.vec3("scale");
      }
    }
    m = Mat4::translate(t) * rot * Mat4::scale(s);
  }
  check_transform(m, r.file() + ": " +
                         r.key(r.has("matrix")  ? "matrix"
                               : r.has("scale") ? "scale"
                                                : "translate"));
  return m;
}

/// The SAX handler parse_json hands to nlohmann's parser: it builds the DOM with the library's
/// own builder (json_sax_dom_parser, what json::parse uses) and, following the events to know
/// where in the document it is, refuses while parsing, and so before an absurd file has filled
/// memory, arrays longer than kMaxInstances, nesting deeper than kMaxJsonDepth and duplicate
/// keys (which the DOM would silently collapse to the last one). Every event costs O(1)
/// (a hash set of keys per open object), so parsing stays linear in the text; the callback
/// parser it replaces rescanned the parent array at every object end.
class GuardedDomBuilder {
 public:
  using number_integer_t = json::number_integer_t;
  using number_unsigned_t = json::number_unsigned_t;
  using number_float_t = json::number_float_t;
  using string_t = json::string_t;
  using binary_t = json::binary_t;

  GuardedDomBuilder(json& root, std::string file) : dom_(root, true), file_(std::move(file)) {}

  bool null() { return element(), dom_.null(); }
  bool boolean(bool v) { return element(), dom_.boolean(v); }
  bool number_integer(number_integer_t v) { return element(), dom_.number_integer(v); }
  bool number_unsigned(number_unsigned_t v) { return element(), dom_.number_unsigned(v); }
  bool number_float(number_float_t v, const string_t& s) { return element(), dom_.number_float(v, s); }
  bool string(string_t& v) { return element(), dom_.string(v); }
  bool binary(binary_t& v) { return element(), dom_.binary(v); }
  bool start_object(std::size_t n) { return open(false), dom_.start_object(n); }
  bool start_array(std::size_t n) { return open(true), dom_.start_array(n); }
  bool end_object() { return --depth_, dom_.end_object(); }
  bool end_array() { return --depth_, dom_.end_array(); }
  bool key(string_t& k) {
    Level& l = levels_[depth_ - 1];
    l.key = k;
    if (!l.keys.insert(k).second) fail("duplicate key");
    return dom_.key(k);
  }
  /// Syntax errors and number overflow: thrown as json::parse_error / json::out_of_range.
  template <class Exception>
  bool parse_error(std::size_t position, const std::string& token, const Exception& ex) {
    return dom_.parse_error(position, token, ex);
  }

  /// Key path of the value being parsed, e.g. instances[3].scale ("" at the top level).
  std::string path() const {
    std::string p;
    for (size_t i = 0; i < depth_; ++i) {
      const Level& l = levels_[i];
      if (l.array && i + 1 < depth_)
        p += "[" + std::to_string(l.count - 1) + "]";
      else if (!l.array && !l.key.empty())
        p += (p.empty() ? "" : ".") + l.key;
    }
    return p;
  }
  [[noreturn]] void fail(const std::string& what) const {
    std::string p = path();
    throw Error(file_, (p.empty() ? "" : p + ": ") + what);
  }

 private:
  struct Level {
    bool array = false;
    size_t count = 0;                     ///< elements so far, for an array
    std::string key;                      ///< current key, for an object
    std::unordered_set<std::string> keys;  ///< keys so far, for an object
  };
  void element() {
    if (depth_ == 0) return;
    Level& l = levels_[depth_ - 1];
    if (l.array && ++l.count > kMaxInstances)
      fail("array has more than " + std::to_string(kMaxInstances) + " elements (the limit)");
  }
  void open(bool array) {
    element();
    if (depth_ == kMaxJsonDepth) fail("nested deeper than " + std::to_string(kMaxJsonDepth) + " levels");
    if (depth_ == levels_.size()) levels_.emplace_back();
    Level& l = levels_[depth_];
    l.array = array;
    l.count = 0;
    l.key.clear();
    // clear() costs the bucket count: after one huge object, start afresh so that its many
    // small siblings do not each pay for its buckets.
    if (l.keys.bucket_count() > 64)
      l.keys = std::unordered_set<std::string>();
    else
      l.keys.clear();
    ++depth_;
  }
  nlohmann::detail::json_sax_dom_parser<json> dom_;
  std::string file_;
  std::vector<Level> levels_;
  size_t depth_ = 0;
};

/// "line L, column C" of byte offset `at` in text.
std::string line_column(const std::string& text, size_t at) {
  size_t line_start = text.rfind('\n', at);
  size_t column = at - (line_start == std::string::npos ? 0 : line_start + 1) + 1;
  return "line " + std::to_string(1 + std::count(text.begin(), text.begin() + std::ptrdiff_t(at), '\n')) +
         ", column " + std::to_string(column);
}

}  // namespace

json parse_json(const std::string& text, const std::string& path) {
  size_t start = text_start(text, path);
  json root;
  GuardedDomBuilder guard(root, path);
  try {
    json::sax_parse(text.begin() + std::ptrdiff_t(start), text.end(), &guard);
    return root;
  } catch (const json::parse_error& e) {
    std::string msg = e.what();
    size_t p = msg.find("parse error");
    throw Error(path, p == std::string::npos ? msg : msg.substr(p));
  } catch (const json::out_of_range& e) {
    // Number overflow (1e400): JSON has no other way to write a non-finite number.
    std::string msg = e.what(), token;
    size_t open = msg.find('\''), close = msg.rfind('\'');
    if (open != std::string::npos && close > open) token = msg.substr(open + 1, close - open - 1);
    size_t at = token.empty() ? std::string::npos : text.find(token, start);
    guard.fail("number " + token + (at == std::string::npos ? "" : " at " + line_column(text, at)) +
               " is out of range: numbers must be finite");
  } catch (const json::exception& e) {
    guard.fail(e.what());
  }
}

namespace {

/// A path with its '%' signs doubled, to stand for itself inside a printf pattern.
std::string escape_percent(const std::string& s) {
  std::string out;
  for (char c : s) {
    out += c;
    if (c == '%') out += '%';
  }
  return out;
}

}  // namespace

SceneDesc parse_scene(const std::string& text, const std::string& path) {
  json root = parse_json(text, path);
  Reader top(root, path, "");
  top.allow({"meshes", "instances", "camera", "lights", "sky", "fps"});
  SceneDesc scene;
  scene.path = path;
  std::string dir = parent_dir(path);
  std::map<std::string, uint32_t> by_name;
  if (!top.has("meshes")) top.fail("missing key 'meshes'");
  const json& meshes = top.array("meshes");
  if (meshes.size() > kMaxMeshes)
    Reader::fail_at(
        path, "meshes",
        "too many meshes (" + std::to_string(meshes.size()) + ", limit " + std::to_string(kMaxMeshes) + ")");
  for (size_t i = 0; i < meshes.size(); ++i) {
    std::string where = "meshes[" + std::to_string(i) + "]";
    Reader m(meshes[i], path, where);
    m.allow({"name", "file", "frames", "quality"});
    if (!m.has("name") || !m.has("file")) m.fail("needs 'name' and 'file'");
    std::string name = m.string("name");
    if (by_name.count(name)) m.fail("duplicate mesh name '" + name + "'");
    std::string file = m.string("file");
    if (file.empty()) Reader::fail_at(path, m.key("file"), "must not be empty");
    Mesh mesh;
    try {
      mesh = load_obj(join_path(dir, file), name);
    } catch (const Error& e) {
      Reader::fail_at(path, m.key("file"), e.what());
    }
    std::string frames;
    if (m.has("frames")) {
      frames = m.string("frames");
      check_frame_pattern(frames, path + ": " + m.key("frames"));
      frames = join_path(escape_percent(dir), frames);
    }
    std::string quality;
    if (m.has("quality")) {
      quality = m.string("quality");
      parse_quality(quality, path + ": " + m.key("quality"));
    }
    by_name[name] = uint32_t(scene.meshes.size());
    scene.meshes.push_back(std::move(mesh));
    scene.frame_patterns.push_back(frames);
    scene.mesh_quality.push_back(quality);
  }
  if (!top.has("instances")) top.fail("missing key 'instances'");
  const json& instances = top.array("instances");
  if (instances.size() > kMaxInstances)
    Reader::fail_at(path, "instances", "too many instances (limit " + std::to_string(kMaxInstances) + ")");
  scene.instances.reserve(instances.size());
  for (size_t i = 0; i < instances.size(); ++i) {
    std::string where = "instances[" + std::to_string(i) + "]";
    Reader r(instances[i], path, where);
    r.allow({"mesh", "translate", "rotate", "scale", "matrix", "color", "mirror", "mask", "motion"});
    if (!r.has("mesh")) r.fail("missing key 'mesh'");
    std::string name = r.string("mesh");
    auto it = by_name.find(name);
    if (it == by_name.end()) Reader::fail_at(path, r.key("mesh"), "unknown mesh '" + name + "'");
    Instance inst;
    inst.mesh = it->second;
    inst.world_from_object = parse_transform(r);
    inst.color = r.rgb("color", inst.color);
    inst.mirror = r.number("mirror", 0);
    check_mirror(inst.mirror, path, r.key("mirror"));
    if (r.has("mask")) {
      const json& m = r.raw("mask");
      const std::string text = m.is_string() ? m.get<std::string>() : "";
      const double number = m.is_number() ? m.get<double>() : 0;
      inst.mask = parse_mask_value(m.is_string() ? &text : nullptr, m.is_number() ? &number : nullptr,
                                   path + ": " + r.key("mask"));
    }
    if (r.has("motion")) {
      Reader mo(r.raw("motion"), path, where + ".motion");
      mo.allow({"spin", "bounce", "period", "phase"});
      if (mo.has("spin")) {
        auto v = mo.numbers("spin", 4);
        inst.motion.spin_axis = {v[0], v[1], v[2]};
        inst.motion.spin_deg_per_s = v[3];
      }
      inst.motion.bounce = mo.vec3("bounce", {0, 0, 0});
      inst.motion.period = mo.number("period", 1);
      inst.motion.phase = mo.number("phase", 0);
      check_motion(inst.motion, path, where + ".motion");
    }
    scene.instances.push_back(inst);
  }
  if (top.has("camera")) {
    Reader c(top.raw("camera"), path, "camera");
    c.allow({"eye", "target", "up", "fov_y"});
    scene.camera.eye = c.vec3("eye", scene.camera.eye);
    scene.camera.target = c.vec3("target", scene.camera.target);
    scene.camera.up = c.vec3("up", scene.camera.up);
    scene.camera.fov_y = c.number("fov_y", 45);
    check_camera(scene.camera, path);
  } else {
    scene.camera = frame_bounds(scene.world_bounds());
  }
  if (top.has("lights")) {
    const json& lights = top.array("lights");
    if (lights.size() > kMaxLights)
      Reader::fail_at(path, "lights",
                      "too many lights (" + std::to_string(lights.size()) + ", limit " +
                          std::to_string(kMaxLights) + ")");
    for (size_t i = 0; i < lights.size(); ++i) {
      std::string where = "lights[" + std::to_string(i) + "]";
      Reader l(lights[i], path, where);
      l.allow({"type", "position", "direction", "intensity"});
      Light light;
      std::string type = l.has("type") ? l.string("type") : "point";
      if (type == "point") {
        light.type = Light::Type::point;
        if (!l.has("position")) l.fail("a point light needs 'position'");
        light.position = l.vec3("position");
      } else if (type == "directional") {
        light.type = Light::Type::directional;
        if (!l.has("direction")) l.fail("a directional light needs 'direction'");
        light.direction = l.vec3("direction");
      } else {
        l.fail("type must be 'point' or 'directional'");
      }
      light.intensity = l.rgb("intensity", light.intensity);
      check_light(light, path, where);
      if (light.type == Light::Type::directional) light.direction = normalize(light.direction);
      scene.lights.push_back(light);
    }
  }
  if (top.has("sky")) {
    Reader s(top.raw("sky"), path, "sky");
    s.allow({"top", "bottom"});
    scene.sky_top = s.rgb("top", scene.sky_top);
    scene.sky_bottom = s.rgb("bottom", scene.sky_bottom);
  }
  scene.fps = top.number("fps", 24);
  check_fps(scene.fps, path);
  return scene;
}

namespace {
std::string scene_where(const SceneDesc& s, const char* what, size_t i) {
  return (s.path.empty() ? std::string("scene") : s.path) + ": " + what + "[" + std::to_string(i) + "]";
}
}  // namespace

void set_instance_transform(SceneDesc& scene, size_t i, const Mat4& world_from_object) {
  const std::string where = scene_where(scene, "instances", i);
  if (i >= scene.instances.size())
    throw Error(where, "no such instance (the scene has " + std::to_string(scene.instances.size()) + ")");
  check_transform(world_from_object, where);
  Instance& inst = scene.instances[i];
  inst.world_from_object = world_from_object;
  inst.motion = Motion{};
  inst.node_chain.reset();
}

void set_mesh_positions(SceneDesc& scene, size_t m, std::vector<Vec3> positions) {
  const std::string where = scene_where(scene, "meshes", m);
  if (m >= scene.meshes.size())
    throw Error(where, "no such mesh (the scene has " + std::to_string(scene.meshes.size()) + ")");
  if (positions.size() != scene.meshes[m].positions.size())
    throw Error(where, std::to_string(positions.size()) + " vertices given, the mesh has " +
                           std::to_string(scene.meshes[m].positions.size()));
  for (size_t v = 0; v < positions.size(); ++v)
    if (!std::isfinite(positions[v].x) || !std::isfinite(positions[v].y) || !std::isfinite(positions[v].z))
      throw Error(where, "vertex " + std::to_string(v) + " is not finite");
  scene.meshes[m].positions = std::move(positions);
}

SceneDesc load_scene(const std::string& path, const CameraChoice& camera) {
  std::string lower = path;
  for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
  if (ends_with(lower, ".gltf") || ends_with(lower, ".glb")) {
    SceneDesc scene = load_gltf(path, camera);
    if (!scene.load_note.empty()) std::fprintf(stderr, "%s\n", scene.load_note.c_str());
    return scene;
  }
  if (camera.index > 0)
    throw Error(path, camera.named(camera.index) + ": the scene has one camera (" + camera.named(0) + ")");
  if (ends_with(lower, ".obj")) {
    SceneDesc scene;
    scene.path = path;
    scene.meshes.push_back(load_obj(path, "mesh"));
    scene.frame_patterns.push_back("");
    scene.instances.push_back(Instance{});
    Aabb b = scene.world_bounds();
    scene.camera = frame_bounds(b);
    scene.lights.push_back(default_light(b));
    return scene;
  }
  return parse_scene(read_file(path, kMaxSceneBytes, Pipes::accepted, "a scene file"), path);
}

}  // namespace clrt
