#include "gltf_check.h"

#include <algorithm>
#include <climits>
#include <functional>
#include <nlohmann/json.hpp>
#include <vector>

#include "core/error.h"

namespace clrt {

namespace {

using nlohmann::json;

/// The glTF component types (5124, INT, is not one; TinyGLTF takes it and 5130, DOUBLE).
const int kComponentTypes[] = {5120, 5121, 5122, 5123, 5125, 5126};
const char* const kAccessorTypes[] = {"SCALAR", "VEC2", "VEC3", "VEC4", "MAT2", "MAT3", "MAT4"};

/// One pass over the JSON: each check names the value by its JSON path, e.g.
/// "meshes[0].primitives[1].indices".
class FieldCheck {
 public:
  FieldCheck(const std::string& path, bool glb) : path_(path), glb_(glb) {}

  void document(const json& doc) const;

 private:
  using Each = std::function<void(const json&, const std::string&)>;

  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(path_, where + ": " + what);
  }
  static std::string at(const std::string& where, const char* key) {
    return where.empty() ? key : where + "." + key;
  }
  static std::string at(const std::string& where, size_t i) { return where + "[" + std::to_string(i) + "]"; }
  /// Member `key` of object `o`, or null when absent (then fails if `required`).
  const json* member(const json& o, const char* key, const std::string& where, bool required = false) const {
    auto it = o.find(key);
    if (it != o.end()) return &*it;
    if (required) fail(at(where, key), "is missing");
    return nullptr;
  }
  /// An index into one of the file's arrays: a whole number 0 .. 2^31 - 1 (TinyGLTF reads an
  /// index as an int, reads any other value as absent and wraps larger ones).
  void index_value(const json& v, const std::string& where) const {
    if (!v.is_number_integer()) fail(where, "not an integer");
    if (v.is_number_unsigned() ? v.get<uint64_t>() > uint64_t(INT_MAX) : v.get<int64_t>() < 0)
      fail(where, v.dump() + " is not an index (0 to " + std::to_string(INT_MAX) + ")");
  }
  void index(const json& o, const char* key, const std::string& where, bool required = false) const {
    if (const json* v = member(o, key, where, required)) index_value(*v, at(where, key));
  }
  /// A count or byte offset: a whole number from 0 (TinyGLTF reads anything else as absent).
  const json* size(const json& o, const char* key, const std::string& where, bool required = false) const {
    const json* v = member(o, key, where, required);
    if (!v) return nullptr;
    if (!v->is_number_integer()) fail(at(where, key), "not an integer");
    if (!v->is_number_unsigned()) fail(at(where, key), v->dump() + " is negative");
    return v;
  }
  void number(const json& o, const char* key, const std::string& where, bool required = false) const {
    const json* v = member(o, key, where, required);
    if (v && !v->is_number()) fail(at(where, key), "not a number");
  }
  const json* string(const json& o, const char* key, const std::string& where, bool required = false) const {
    const json* v = member(o, key, where, required);
    if (v && !v->is_string()) fail(at(where, key), "not a string");
    return v;
  }
  const json* object(const json& o, const char* key, const std::string& where, bool required = false) const {
    const json* v = member(o, key, where, required);
    if (v && !v->is_object()) fail(at(where, key), "not an object");
    return v;
  }
  /// An array of `count` numbers (any count when 0).
  void numbers(const json& o, const char* key, const std::string& where, size_t count) const {
    const json* v = array(o, key, where);
    if (!v) return;
    std::string w = at(where, key);
    for (size_t i = 0; i < v->size(); ++i)
      if (!(*v)[i].is_number()) fail(at(w, i), "not a number");
    if (count && v->size() != count) fail(w, "must have " + std::to_string(count) + " numbers");
  }
  /// An array of indices, or of strings.
  void indices(const json& o, const char* key, const std::string& where) const {
    const json* v = array(o, key, where);
    for (size_t i = 0; v && i < v->size(); ++i) index_value((*v)[i], at(at(where, key), i));
  }
  void strings(const json& o, const char* key, const std::string& where) const {
    const json* v = array(o, key, where);
    for (size_t i = 0; v && i < v->size(); ++i)
      if (!(*v)[i].is_string()) fail(at(at(where, key), i), "not a string");
  }
  const json* array(const json& o, const char* key, const std::string& where, bool required = false) const {
    const json* v = member(o, key, where, required);
    if (v && !v->is_array()) fail(at(where, key), "not an array");
    return v;
  }
  /// An array of objects, each handed to `each` with its path; `required` ones must have one.
  void objects(const json& o, const char* key, const std::string& where, const Each& each,
               bool required = false) const {
    const json* v = array(o, key, where, required);
    if (!v) return;
    std::string w = at(where, key);
    if (required && v->empty()) fail(w, "is empty");
    for (size_t i = 0; i < v->size(); ++i) {
      if (!(*v)[i].is_object()) fail(at(w, i), "not an object");
      each((*v)[i], at(w, i));
    }
  }
  /// A texture reference (textureInfo): an object with an index and a texCoord.
  void texture_info(const json& o, const char* key, const std::string& where) const {
    if (const json* t = object(o, key, where)) {
      index(*t, "index", at(where, key), true);
      index(*t, "texCoord", at(where, key));
    }
  }

  void node(const json& n, const std::string& where) const;
  void mesh(const json& m, const std::string& where) const;
  void accessor(const json& a, const std::string& where) const;
  void buffer_view(const json& v, const std::string& where) const;
  /// `first`: buffers[0], which in a GLB file may be its BIN chunk.
  void buffer(const json& b, const std::string& where, bool first) const;
  void image(const json& i, const std::string& where) const;
  void material(const json& m, const std::string& where) const;
  void camera(const json& c, const std::string& where) const;
  void animation(const json& a, const std::string& where) const;
  void light(const json& l, const std::string& where) const;

  std::string path_;
  bool glb_;
};

void FieldCheck::node(const json& n, const std::string& where) const {
  index(n, "mesh", where);
  index(n, "camera", where);
  indices(n, "children", where);
  numbers(n, "matrix", where, 16);
  numbers(n, "translation", where, 3);
  numbers(n, "rotation", where, 4);
  numbers(n, "scale", where, 3);
  // TinyGLTF drops the TRS of a node that has a matrix; glTF allows one or the other.
  if (n.contains("matrix") && (n.contains("translation") || n.contains("rotation") || n.contains("scale")))
    fail(where, "has both a matrix and translation, rotation or scale");
  object(n, "extensions", where);
}

void FieldCheck::mesh(const json& m, const std::string& where) const {
  objects(
      m, "primitives", where,
      [&](const json& p, const std::string& pw) {
        const json& attributes = *object(p, "attributes", pw, true);
        for (auto it = attributes.begin(); it != attributes.end(); ++it)
          index_value(it.value(), pw + ".attributes." + it.key());
        index(p, "indices", pw);
        index(p, "material", pw);
        index(p, "mode", pw);
      },
      true);
}

void FieldCheck::accessor(const json& a, const std::string& where) const {
  index(a, "bufferView", where);
  size(a, "byteOffset", where);
  size(a, "count", where, true);
  const json* c = member(a, "componentType", where, true);
  index_value(*c, at(where, "componentType"));
  if (std::find(std::begin(kComponentTypes), std::end(kComponentTypes), c->get<int>()) ==
      std::end(kComponentTypes))
    fail(at(where, "componentType"), c->dump() + " is not one of 5120, 5121, 5122, 5123, 5125, 5126");
  const std::string& type = string(a, "type", where, true)->get_ref<const std::string&>();
  if (std::find(std::begin(kAccessorTypes), std::end(kAccessorTypes), type) == std::end(kAccessorTypes))
    fail(at(where, "type"), "'" + type + "' is not SCALAR, VEC2, VEC3, VEC4, MAT2, MAT3 or MAT4");
  if (const json* v = member(a, "normalized", where); v && !v->is_boolean())
    fail(at(where, "normalized"), "not a boolean");
}

void FieldCheck::buffer_view(const json& v, const std::string& where) const {
  index(v, "buffer", where, true);
  size(v, "byteOffset", where);
  size(v, "byteLength", where, true);
  if (const json* s = size(v, "byteStride", where)) {
    // TinyGLTF takes 0 as tightly packed, as an absent stride.
    uint64_t stride = s->get<uint64_t>();
    if (stride > 252 || stride % 4)
      fail(at(where, "byteStride"), std::to_string(stride) + " is not a multiple of 4 from 4 to 252");
  }
}

void FieldCheck::buffer(const json& b, const std::string& where, bool first) const {
  size(b, "byteLength", where, true);
  // Without a uri, TinyGLTF gives any buffer of a GLB its BIN chunk.
  if (!string(b, "uri", where)) {
    if (!glb_) fail(at(where, "uri"), "is missing (only a GLB file has a buffer without one)");
    if (!first) fail(at(where, "uri"), "is missing (only the first buffer of a GLB file is its BIN chunk)");
  }
}

void FieldCheck::image(const json& i, const std::string& where) const {
  bool uri = string(i, "uri", where), view = member(i, "bufferView", where);
  index(i, "bufferView", where);
  if (uri == view)
    fail(where, uri ? "has both a uri and a bufferView" : "has neither a uri nor a bufferView");
}

void FieldCheck::material(const json& m, const std::string& where) const {
  if (const json* pbr = object(m, "pbrMetallicRoughness", where)) {
    std::string pw = at(where, "pbrMetallicRoughness");
    numbers(*pbr, "baseColorFactor", pw, 4);
    number(*pbr, "metallicFactor", pw);
    number(*pbr, "roughnessFactor", pw);
    texture_info(*pbr, "baseColorTexture", pw);
    texture_info(*pbr, "metallicRoughnessTexture", pw);
  }
  string(m, "alphaMode", where);
  numbers(m, "emissiveFactor", where, 3);
  texture_info(m, "normalTexture", where);
  texture_info(m, "occlusionTexture", where);
  texture_info(m, "emissiveTexture", where);
}

void FieldCheck::camera(const json& c, const std::string& where) const {
  const std::string& type = string(c, "type", where, true)->get_ref<const std::string&>();
  if (type != "perspective" && type != "orthographic")
    fail(at(where, "type"), "'" + type + "' is not perspective or orthographic");
  const json& p = *object(c, type.c_str(), where, true);
  std::string pw = at(where, type.c_str());
  static const std::vector<const char*> kPerspective = {"yfov", "znear"},
                                        kOrthographic = {"xmag", "ymag", "zfar", "znear"};
  for (const char* key : type == "perspective" ? kPerspective : kOrthographic) number(p, key, pw, true);
}

void FieldCheck::animation(const json& a, const std::string& where) const {
  objects(
      a, "channels", where,
      [&](const json& ch, const std::string& cw) {
        index(ch, "sampler", cw, true);
        const json& target = *object(ch, "target", cw, true);
        index(target, "node", at(cw, "target"));
        string(target, "path", at(cw, "target"), true);
      },
      true);
  objects(
      a, "samplers", where,
      [&](const json& s, const std::string& sw) {
        index(s, "input", sw, true);
        index(s, "output", sw, true);
        string(s, "interpolation", sw);
      },
      true);
}

void FieldCheck::light(const json& l, const std::string& where) const {
  if (string(l, "type", where, true)->get_ref<const std::string&>() == "spot") object(l, "spot", where, true);
  numbers(l, "color", where, 3);
  number(l, "intensity", where);
  number(l, "range", where);
}

void FieldCheck::document(const json& doc) const {
  if (!doc.is_object()) return;  // TinyGLTF says so
  strings(doc, "extensionsUsed", "");
  strings(doc, "extensionsRequired", "");
  index(doc, "scene", "");
  objects(doc, "scenes", "", [&](const json& s, const std::string& w) { indices(s, "nodes", w); });
  objects(doc, "nodes", "", [&](const json& n, const std::string& w) { node(n, w); });
  objects(doc, "meshes", "", [&](const json& m, const std::string& w) { mesh(m, w); });
  objects(doc, "accessors", "", [&](const json& a, const std::string& w) { accessor(a, w); });
  objects(doc, "bufferViews", "", [&](const json& v, const std::string& w) { buffer_view(v, w); });
  size_t buffers = 0;
  objects(doc, "buffers", "", [&](const json& b, const std::string& w) { buffer(b, w, buffers++ == 0); });
  objects(doc, "materials", "", [&](const json& m, const std::string& w) { material(m, w); });
  objects(doc, "textures", "", [&](const json& t, const std::string& w) {
    index(t, "source", w);
    index(t, "sampler", w);
  });
  objects(doc, "images", "", [&](const json& i, const std::string& w) { image(i, w); });
  objects(doc, "samplers", "", [](const json&, const std::string&) {});
  objects(doc, "cameras", "", [&](const json& c, const std::string& w) { camera(c, w); });
  objects(doc, "animations", "", [&](const json& a, const std::string& w) { animation(a, w); });
  if (const json* ext = object(doc, "extensions", ""))
    if (const json* lights = object(*ext, "KHR_lights_punctual", "extensions"))
      objects(*lights, "lights", "extensions.KHR_lights_punctual",
              [&](const json& l, const std::string& w) { light(l, w); });
}

}  // namespace

void check_gltf_fields(std::string_view text, bool glb, const std::string& path) {
  json doc = json::parse(text.begin(), text.end(), nullptr, false);
  if (doc.is_discarded()) return;
  FieldCheck(path, glb).document(doc);
}

}  // namespace clrt
