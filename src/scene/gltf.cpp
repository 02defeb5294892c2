#include "gltf.h"

#include <stb_image.h>
#include <tiny_gltf.h>

#include <algorithm>
#include <cctype>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstring>
#include <map>

#include "bvh/index_limits.h"
#include "core/error.h"
#include "core/file_util.h"
#include "gltf_check.h"

namespace clrt {

namespace {

constexpr uint32_t kGlbMagic = 0x46546C67;  // "glTF"
constexpr uint32_t kChunkJson = 0x4E4F534A, kChunkBin = 0x004E4942;
/// Deepest node hierarchy accepted (the walk is recursive).
constexpr size_t kMaxNodeDepth = 1024;
/// Extensions clrt reads, or that change nothing it reads (FB_ngon_encoding only says how
/// polygons were split into the triangles given).
const char* const kSupportedExtensions[] = {"KHR_lights_punctual", "FB_ngon_encoding"};

bool supported_extension(const std::string& name) {
  for (const char* s : kSupportedExtensions)
    if (name == s) return true;
  return false;
}

uint32_t le32(const std::string& d, size_t at) {
  uint32_t v;
  std::memcpy(&v, d.data() + at, 4);
  return v;
}

/// First line of a TinyGLTF message, without its trailing newline, and with any base64 data
/// it quotes (a data URI can be megabytes) cut after 16 characters.
std::string first_line(const std::string& s) {
  std::string line = s.substr(0, s.find('\n'));
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.pop_back();
  size_t at = line.find("base64,");
  if (at != std::string::npos) {
    size_t from = at + 7, to = from;
    while (to < line.size() &&
           (std::isalnum(uint8_t(line[to])) || line[to] == '+' || line[to] == '/' || line[to] == '='))
      ++to;
    if (to - from > 16) line.replace(from + 16, to - from - 16, "...");
  }
  return line;
}

/// A URI's %XX escapes decoded (glTF URIs are percent-encoded; TinyGLTF leaves image URIs as
/// they are when it does not read the file).
std::string decode_uri(const std::string& uri) {
  std::string out;
  for (size_t i = 0; i < uri.size(); ++i) {
    if (uri[i] == '%' && i + 2 < uri.size() && std::isxdigit(uint8_t(uri[i + 1])) &&
        std::isxdigit(uint8_t(uri[i + 2]))) {
      out += char(std::stoi(uri.substr(i + 1, 2), nullptr, 16));
      i += 2;
    } else {
      out += uri[i];
    }
  }
  return out;
}

/// File access for TinyGLTF (external buffers): regular files and pipes through clrt's
/// read_file, capped at the scene-file limit; the reason a read failed is kept for the message.
struct FileAccess {
  std::string error;
};

bool file_exists(const std::string& path, void* user) {
  try {
    check_readable(path, Pipes::refused);
    return true;
  } catch (const Error& e) {
    static_cast<FileAccess*>(user)->error = e.what();
    return false;
  }
}

std::string expand_path(const std::string& path, void*) { return path; }

bool read_whole_file(std::vector<unsigned char>* out, std::string* err, const std::string& path, void* user) {
  try {
    std::string data = read_file(path, kMaxSceneBytes, Pipes::refused, "a glTF buffer");
    out->assign(data.begin(), data.end());
    return true;
  } catch (const Error& e) {
    static_cast<FileAccess*>(user)->error = e.what();
    if (err) *err += e.what();
    return false;
  }
}

bool write_whole_file(std::string*, const std::string&, const std::vector<unsigned char>&, void*) {
  return false;
}

/// TinyGLTF's image hook for embedded images: keeps the encoded bytes (clrt decodes textures
/// when it renders) after checking that stb_image can read their header. `user` is the model
/// being loaded: TinyGLTF 2.7 hands over an image's bufferView without checking that it lies
/// in its buffer, so that is checked here before a byte is read.
bool keep_image(tinygltf::Image* image, const int index, std::string* err, std::string*, int, int,
                const unsigned char* bytes, int size, void* user) {
  std::string where = "images[" + std::to_string(index) + "]";
  const tinygltf::Model& model = *static_cast<const tinygltf::Model*>(user);
  if (image->bufferView >= 0) {
    const tinygltf::BufferView& v = model.bufferViews[size_t(image->bufferView)];
    size_t buffer_bytes = model.buffers[size_t(v.buffer)].data.size();
    if (v.byteOffset > buffer_bytes || v.byteLength > buffer_bytes - v.byteOffset || size < 0) {
      if (err)
        *err += where + ": bufferViews[" + std::to_string(image->bufferView) +
                "] lies past the end of buffers[" + std::to_string(v.buffer) + "]";
      return false;
    }
  }
  int w, h, n;
  if (!stbi_info_from_memory(bytes, size, &w, &h, &n)) {
    if (err) *err += where + ": cannot read the image: " + stbi_failure_reason();
    return false;
  }
  image->image.assign(bytes, bytes + size);
  image->width = w, image->height = h;
  return true;
}

/// Where one accessor's elements lie, validated against its view and buffer.
struct AccessorData {
  const unsigned char* base = nullptr;  ///< first element, or null for an all-zero accessor
  size_t stride = 0, count = 0;
  int component_type = 0, components = 0;
  bool normalized = false;
};

size_t component_bytes(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return 1;
    case TINYGLTF_COMPONENT_TYPE_SHORT:
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return 2;
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return 4;
    default:
      return 0;
  }
}

const char* type_name(int type) {
  switch (type) {
    case TINYGLTF_TYPE_SCALAR:
      return "SCALAR";
    case TINYGLTF_TYPE_VEC2:
      return "VEC2";
    case TINYGLTF_TYPE_VEC3:
      return "VEC3";
    case TINYGLTF_TYPE_VEC4:
      return "VEC4";
    case TINYGLTF_TYPE_MAT2:
      return "MAT2";
    case TINYGLTF_TYPE_MAT3:
      return "MAT3";
    case TINYGLTF_TYPE_MAT4:
      return "MAT4";
    default:
      return "of an unknown type";
  }
}

const char* component_name(int type) {
  switch (type) {
    case TINYGLTF_COMPONENT_TYPE_BYTE:
      return "BYTE";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return "UNSIGNED_BYTE";
    case TINYGLTF_COMPONENT_TYPE_SHORT:
      return "SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT:
      return "UNSIGNED_SHORT";
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT:
      return "UNSIGNED_INT";
    case TINYGLTF_COMPONENT_TYPE_FLOAT:
      return "FLOAT";
    default:
      return "an unknown component type";
  }
}

/// Component c of element i, converted as the accessor says (normalized integers to 0..1 or
/// -1..1, as glTF defines them).
double component(const AccessorData& a, size_t i, int c) {
  if (!a.base) return 0;
  const unsigned char* p = a.base + i * a.stride + size_t(c) * component_bytes(a.component_type);
  switch (a.component_type) {
    case TINYGLTF_COMPONENT_TYPE_FLOAT: {
      float f;
      std::memcpy(&f, p, 4);
      return f;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT: {
      uint32_t v;
      std::memcpy(&v, p, 4);
      return v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT: {
      uint16_t v;
      std::memcpy(&v, p, 2);
      return a.normalized ? v / 65535.0 : v;
    }
    case TINYGLTF_COMPONENT_TYPE_SHORT: {
      int16_t v;
      std::memcpy(&v, p, 2);
      return a.normalized ? std::max(v / 32767.0, -1.0) : v;
    }
    case TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE:
      return a.normalized ? *p / 255.0 : *p;
    default:
      return a.normalized ? std::max(int8_t(*p) / 127.0, -1.0) : int8_t(*p);
  }
}

/// The glTF reader: validates what clrt uses, converts it, and counts what it leaves out.
class Loader {
 public:
  /// `file_bytes`: size of the file read, the bound on accessors without data.
  Loader(const std::string& path, tinygltf::Model& model, size_t file_bytes)
      : path_(path), dir_(parent_dir(path)), model_(model), file_bytes_(file_bytes) {}

  /// The scene: meshes, nodes walked into instances, the camera `camera` picks, lights, load note.
  SceneDesc load(const CameraChoice& camera);

 private:
  /// Throws "file: where: what", `where` being the glTF path of the value.
  [[noreturn]] void fail(const std::string& where, const std::string& what) const {
    throw Error(path_, where + ": " + what);
  }
  /// Counts one more occurrence of a feature left out, for the load note (first-seen order).
  void ignore(const std::string& what, size_t n = 1) {
    for (auto& [name, count] : ignored_)
      if (name == what) {
        count += n;
        return;
      }
    ignored_.emplace_back(what, n);
  }
  /// Fails unless `index` names an element of `list`.
  template <class T>
  void check_index(int index, const std::vector<T>& list, const char* kind, const std::string& where) const {
    if (index < 0 || size_t(index) >= list.size())
      fail(where, std::string(kind) + " " + std::to_string(index) + " does not exist (the file has " +
                      std::to_string(list.size()) + ")");
  }
  /// Fails on NaN and infinities.
  void check_finite(double v, const std::string& where) const {
    if (!std::isfinite(v)) fail(where, "must be finite");
  }

  /// Accessor `index` checked against the expected type and component types, and its bytes
  /// against its view and buffer, with overflow-checked arithmetic.
  AccessorData accessor(int index, const std::string& where, int type, std::initializer_list<int> components);
  /// All elements of an accessor as doubles (normalized integers converted), each finite.
  std::vector<double> read(int index, const std::string& where, int type,
                           std::initializer_list<int> components);
  /// Required extensions clrt lacks are errors, used ones are noted; sparse data is refused.
  void check_extensions();
  /// One clrt mesh per triangle primitive, with its material, into parts_.
  void load_meshes();
  /// Colour, mirror and diffuse texture of material `index` (-1: glTF's default).
  void load_material(int index, Mesh& mesh, Vec3d& color, double& mirror, bool has_uvs);
  /// Translation, rotation and scale channels into tracks_, checked.
  void load_animations();
  /// Depth-first walk from `node` with its parent's world transform at t = 0; `chain` holds
  /// the path from the root. Cycles, shared children and deep trees are errors.
  void walk(int node, const Mat4& parent, std::vector<int>& chain);
  /// The node's own transform (matrix or TRS), with its tracks when animated.
  NodeTransform local_transform(int node);
  /// What the node carries: a camera, a light, instances of its mesh's primitives.
  void place(int node, const Mat4& world, const std::vector<int>& chain);

  std::string path_, dir_;
  tinygltf::Model& model_;
  size_t file_bytes_;
  SceneDesc scene_;
  std::vector<std::pair<std::string, size_t>> ignored_;
  /// Per glTF mesh: its clrt meshes (one per triangle primitive) with their colour and mirror.
  struct Part {
    uint32_t mesh;
    Vec3d color;
    double mirror;
  };
  std::vector<std::vector<Part>> parts_;
  /// Per node: translation, rotation, scale tracks from the animations.
  std::map<int, std::shared_ptr<std::array<KeyTrack, 3>>> tracks_;
  std::vector<uint8_t> state_;                 ///< per node: 0 unvisited, 1 on the walk's path, 2 done
  std::vector<std::pair<Mat4, int>> cameras_;  ///< world transform and camera index, walk order
  bool camera_animated_ = false;
};

AccessorData Loader::accessor(int index, const std::string& where, int type,
                              std::initializer_list<int> components) {
  check_index(index, model_.accessors, "accessor", where);
  const tinygltf::Accessor& a = model_.accessors[size_t(index)];
  std::string at = where + " (accessors[" + std::to_string(index) + "])";
  if (a.type != type) fail(at, std::string("is ") + type_name(a.type) + ", expected " + type_name(type));
  if (std::find(components.begin(), components.end(), a.componentType) == components.end()) {
    std::string allowed;
    for (int c : components) allowed += (allowed.empty() ? "" : " or ") + std::string(component_name(c));
    fail(at,
         std::string("has components of type ") + component_name(a.componentType) + ", expected " + allowed);
  }
  AccessorData d;
  d.count = a.count;
  d.component_type = a.componentType;
  d.components = tinygltf::GetNumComponentsInType(uint32_t(a.type));
  d.normalized = a.normalized;
  const size_t element = component_bytes(a.componentType) * size_t(d.components);
  // Counts past 2^32 cannot be indexed by clrt's 32-bit meshes.
  if (a.count > size_t(UINT32_MAX)) fail(at, "count " + std::to_string(a.count) + " is past 2^32");
  if (a.bufferView < 0) {
    // No data: all zeros (sparse accessors are refused before this). Bounded by the file's
    // size, so that a few bytes of JSON cannot ask for gigabytes.
    if (a.count > file_bytes_)
      fail(at, "count " + std::to_string(a.count) +
                   " without a bufferView is more elements than the file has bytes");
    d.stride = element;
    return d;
  }
  // The view must lie in its buffer, the elements in the view (the last one needs only its own
  // bytes, not a whole stride).
  check_index(a.bufferView, model_.bufferViews, "bufferView", at);
  const tinygltf::BufferView& v = model_.bufferViews[size_t(a.bufferView)];
  std::string view = "bufferViews[" + std::to_string(a.bufferView) + "]";
  check_index(v.buffer, model_.buffers, "buffer", view);
  const std::vector<unsigned char>& data = model_.buffers[size_t(v.buffer)].data;
  if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset)
    fail(view, "bytes " + std::to_string(v.byteOffset) + " + " + std::to_string(v.byteLength) +
                   " lie past the end of buffers[" + std::to_string(v.buffer) + "] (" +
                   std::to_string(data.size()) + " bytes)");
  // Stride 0 means tightly packed elements.
  d.stride = v.byteStride == 0 ? element : v.byteStride;
  if (d.stride < element)
    fail(view, "byteStride " + std::to_string(v.byteStride) + " is smaller than the element of " +
                   std::to_string(element) + " bytes of accessors[" + std::to_string(index) + "]");
  if (a.count > 0) {
    unsigned long long need;
    bool overflow =
        __builtin_mul_overflow((unsigned long long)(a.count - 1), (unsigned long long)d.stride, &need) ||
        __builtin_add_overflow(need, (unsigned long long)element, &need) ||
        __builtin_add_overflow(need, (unsigned long long)a.byteOffset, &need);
    if (overflow || need > v.byteLength)
      fail(at, std::to_string(a.count) + " elements from byteOffset " + std::to_string(a.byteOffset) +
                   " need " + (overflow ? std::string("more than 2^64") : std::to_string(need)) +
                   " bytes of " + view + ", which has " + std::to_string(v.byteLength));
  }
  d.base = data.data() + v.byteOffset + a.byteOffset;
  return d;
}

std::vector<double> Loader::read(int index, const std::string& where, int type,
                                 std::initializer_list<int> components) {
  AccessorData d = accessor(index, where, type, components);
  std::vector<double> out(d.count * size_t(d.components));
  for (size_t i = 0; i < d.count; ++i)
    for (int c = 0; c < d.components; ++c) {
      double v = component(d, i, c);
      if (!std::isfinite(v))
        fail(where,
             "element " + std::to_string(i) + " of accessors[" + std::to_string(index) + "] is not finite");
      out[i * size_t(d.components) + size_t(c)] = v;
    }
  return out;
}

void Loader::check_extensions() {
  for (const std::string& e : model_.extensionsRequired)
    if (!supported_extension(e)) throw Error(path_, "extensionsRequired: " + e + " is not supported by clrt");
  for (const std::string& e : model_.extensionsUsed)
    if (!supported_extension(e)) ignore("extension " + e);
  for (size_t i = 0; i < model_.accessors.size(); ++i)
    if (model_.accessors[i].sparse.isSparse)
      fail("accessors[" + std::to_string(i) + "]", "sparse accessors are not supported");
}

void Loader::load_material(int index, Mesh& mesh, Vec3d& color, double& mirror, bool has_uvs) {
  color = {1, 1, 1};
  mirror = 0;
  if (index < 0) return;  // glTF's default material: white, dielectric
  const tinygltf::Material& m = model_.materials[size_t(index)];
  std::string where = "materials[" + std::to_string(index) + "].pbrMetallicRoughness";
  const tinygltf::PbrMetallicRoughness& pbr = m.pbrMetallicRoughness;
  // Base colour: the factor's alpha and alphaMode are transparency, which clrt does not render.
  if (pbr.baseColorFactor.size() != 4) fail(where + ".baseColorFactor", "must have 4 numbers");
  color = {pbr.baseColorFactor[0], pbr.baseColorFactor[1], pbr.baseColorFactor[2]};
  check_rgb(color, path_, where + ".baseColorFactor");
  double metal = pbr.metallicFactor, rough = pbr.roughnessFactor;
  if (!(metal >= 0 && metal <= 1)) fail(where + ".metallicFactor", "must be in 0..1");
  if (!(rough >= 0 && rough <= 1)) fail(where + ".roughnessFactor", "must be in 0..1");
  // A polished metal is a mirror; roughness blurs reflection away, which clrt cannot do.
  mirror = metal * (1 - rough);
  if (pbr.baseColorFactor[3] != 1 || m.alphaMode != "OPAQUE") ignore("transparency (alpha)");
  if (pbr.metallicRoughnessTexture.index >= 0) ignore("metallic-roughness textures");
  if (m.normalTexture.index >= 0) ignore("normal textures");
  if (m.occlusionTexture.index >= 0) ignore("occlusion textures");
  if (m.emissiveTexture.index >= 0 ||
      (m.emissiveFactor.size() == 3 &&
       (m.emissiveFactor[0] != 0 || m.emissiveFactor[1] != 0 || m.emissiveFactor[2] != 0)))
    ignore("emission");
  // The base colour texture: only on TEXCOORD_0, and only where the primitive has it.
  int tex = pbr.baseColorTexture.index;
  if (tex < 0) return;
  std::string tex_where = where + ".baseColorTexture";
  check_index(tex, model_.textures, "texture", tex_where);
  if (pbr.baseColorTexture.texCoord != 0) {
    ignore("base colour textures on TEXCOORD_1 or later");
    return;
  }
  if (!has_uvs) {
    ignore("textures on primitives without TEXCOORD_0");
    return;
  }
  // clrt's sampler repeats; other wrap modes are noted.
  const tinygltf::Texture& t = model_.textures[size_t(tex)];
  std::string texture_where = "textures[" + std::to_string(tex) + "]";
  if (t.sampler >= 0) {
    check_index(t.sampler, model_.samplers, "sampler", texture_where);
    const tinygltf::Sampler& s = model_.samplers[size_t(t.sampler)];
    if (s.wrapS != TINYGLTF_TEXTURE_WRAP_REPEAT || s.wrapT != TINYGLTF_TEXTURE_WRAP_REPEAT)
      ignore("texture wrap modes other than REPEAT (textures repeat)");
  }
  if (t.source < 0) fail(texture_where, "has no image source");
  check_index(t.source, model_.images, "image", texture_where);
  const tinygltf::Image& img = model_.images[size_t(t.source)];
  std::string image_where = "images[" + std::to_string(t.source) + "]";
  if (!img.uri.empty() && img.bufferView < 0 && img.image.empty()) {
    // An external file: checked here, decoded when rendering (as OBJ map_Kd textures are).
    mesh.diffuse_texture = join_path(dir_, decode_uri(img.uri));
    try {
      check_readable(mesh.diffuse_texture, Pipes::refused);
    } catch (const Error& e) {
      fail(image_where + ".uri", e.what());
    }
    return;
  }
  if (img.bufferView >= 0 && img.image.empty()) {
    // TinyGLTF leaves the bytes of an image in a bufferView to the caller.
    check_index(img.bufferView, model_.bufferViews, "bufferView", image_where);
    const tinygltf::BufferView& v = model_.bufferViews[size_t(img.bufferView)];
    check_index(v.buffer, model_.buffers, "buffer", image_where);
    const std::vector<unsigned char>& data = model_.buffers[size_t(v.buffer)].data;
    if (v.byteOffset > data.size() || v.byteLength > data.size() - v.byteOffset ||
        v.byteLength > size_t(INT_MAX))
      fail(image_where, "its bufferView lies past the end of its buffer");
    std::string encoded(reinterpret_cast<const char*>(data.data() + v.byteOffset), v.byteLength);
    int w, h, n;
    if (!stbi_info_from_memory(reinterpret_cast<const unsigned char*>(encoded.data()), int(encoded.size()),
                               &w, &h, &n))
      fail(image_where, std::string("cannot read the image: ") + stbi_failure_reason());
    mesh.texture_data = std::make_shared<const std::string>(std::move(encoded));
  } else if (!img.image.empty()) {
    mesh.texture_data = std::make_shared<const std::string>(img.image.begin(), img.image.end());
  } else {
    fail(image_where, "has no data");
  }
  mesh.diffuse_texture = path_ + "#" + image_where;
}

void Loader::load_meshes() {
  const std::initializer_list<int> kFloat = {TINYGLTF_COMPONENT_TYPE_FLOAT};
  const std::initializer_list<int> kUv = {TINYGLTF_COMPONENT_TYPE_FLOAT,
                                          TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                          TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
  const std::initializer_list<int> kIndex = {TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
                                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT,
                                             TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT};
  parts_.resize(model_.meshes.size());
  for (size_t mi = 0; mi < model_.meshes.size(); ++mi) {
    const tinygltf::Mesh& gm = model_.meshes[mi];
    for (size_t pi = 0; pi < gm.primitives.size(); ++pi) {
      const tinygltf::Primitive& p = gm.primitives[pi];
      std::string where = "meshes[" + std::to_string(mi) + "].primitives[" + std::to_string(pi) + "]";
      // Only triangle lists; the rest is named in the load note.
      if (p.mode != -1 && p.mode != TINYGLTF_MODE_TRIANGLES) {
        ignore("non-triangle primitives (points, lines, strips, fans)");
        continue;
      }
      if (!p.targets.empty()) ignore("morph targets", p.targets.size());
      for (const auto& [name, acc] : p.attributes)
        if (name != "POSITION" && name != "NORMAL" && name != "TEXCOORD_0")
          ignore("vertex attribute " + name);
      // Positions first: every other attribute must have as many elements.
      auto pos_it = p.attributes.find("POSITION");
      if (pos_it == p.attributes.end()) fail(where + ".attributes", "has no POSITION");
      std::string pos_where = where + ".attributes.POSITION";
      std::vector<double> pos = read(pos_it->second, pos_where, TINYGLTF_TYPE_VEC3, kFloat);
      size_t vertex_count = pos.size() / 3;
      std::vector<double> normals, uvs;
      auto attribute = [&](const char* name, int type, std::initializer_list<int> comps,
                           std::vector<double>& out) {
        auto it = p.attributes.find(name);
        if (it == p.attributes.end()) return;
        std::string w = where + ".attributes." + name;
        out = read(it->second, w, type, comps);
        size_t n = out.size() / size_t(tinygltf::GetNumComponentsInType(uint32_t(type)));
        if (n != vertex_count)
          fail(w, "has " + std::to_string(n) + " elements, POSITION has " + std::to_string(vertex_count));
      };
      attribute("NORMAL", TINYGLTF_TYPE_VEC3, kFloat, normals);
      attribute("TEXCOORD_0", TINYGLTF_TYPE_VEC2, kUv, uvs);
      if (p.attributes.count("TEXCOORD_0") &&
          model_.accessors[size_t(p.attributes.at("TEXCOORD_0"))].componentType !=
              TINYGLTF_COMPONENT_TYPE_FLOAT &&
          !model_.accessors[size_t(p.attributes.at("TEXCOORD_0"))].normalized)
        fail(where + ".attributes.TEXCOORD_0", "integer texture coordinates must be normalized");
      Mesh mesh;
      mesh.name = (gm.name.empty() ? "mesh" + std::to_string(mi) : gm.name) +
                  (gm.primitives.size() > 1 ? "/" + std::to_string(pi) : "");
      mesh.file = path_;
      mesh.positions.resize(vertex_count);
      for (size_t v = 0; v < vertex_count; ++v) {
        Vec3 f{float(pos[3 * v]), float(pos[3 * v + 1]), float(pos[3 * v + 2])};
        mesh.positions[v] = f;
      }
      // Indices checked one by one against the vertex count; without them the vertices are taken
      // in threes.
      if (p.indices >= 0) {
        std::string iw = where + ".indices";
        AccessorData d = accessor(p.indices, iw, TINYGLTF_TYPE_SCALAR, kIndex);
        mesh.indices.resize(d.count);
        for (size_t i = 0; i < d.count; ++i) {
          double v = component(d, i, 0);
          if (v >= double(vertex_count))
            fail(iw, "index " + std::to_string(uint64_t(v)) + " past the vertex count " +
                         std::to_string(vertex_count));
          mesh.indices[i] = uint32_t(v);
        }
      } else {
        mesh.indices.resize(vertex_count);
        for (size_t i = 0; i < vertex_count; ++i) mesh.indices[i] = uint32_t(i);
      }
      if (mesh.indices.size() % 3 != 0)
        fail(p.indices >= 0 ? where + ".indices" : pos_where,
             std::to_string(mesh.indices.size()) + " corners is not a whole number of triangles");
      if (mesh.triangle_count() > kMaxBlasTriangles)
        fail(where, std::to_string(mesh.triangle_count()) + " triangles is past the limit of one mesh");
      // clrt stores normals and texture coordinates per triangle corner.
      if (!normals.empty()) mesh.corner_normals.reserve(mesh.indices.size());
      if (!uvs.empty()) mesh.corner_uvs.reserve(2 * mesh.indices.size());
      for (uint32_t c : mesh.indices) {
        if (!normals.empty())
          mesh.corner_normals.push_back(
              Vec3{float(normals[3 * c]), float(normals[3 * c + 1]), float(normals[3 * c + 2])});
        if (!uvs.empty()) {
          // glTF puts v = 0 at the top of the image, OBJ (and clrt's sampler) at the bottom.
          mesh.corner_uvs.push_back(float(uvs[2 * c]));
          mesh.corner_uvs.push_back(float(1.0 - uvs[2 * c + 1]));
        }
      }
      // The material goes with the part: per instance (colour, mirror) and per mesh (texture).
      Part part;
      if (p.material >= 0) check_index(p.material, model_.materials, "material", where + ".material");
      load_material(p.material, mesh, part.color, part.mirror, !uvs.empty());
      part.mesh = uint32_t(scene_.meshes.size());
      scene_.meshes.push_back(std::move(mesh));
      scene_.frame_patterns.push_back("");
      parts_[mi].push_back(part);
    }
  }
}

void Loader::load_animations() {
  const std::initializer_list<int> kTimes = {TINYGLTF_COMPONENT_TYPE_FLOAT};
  const std::initializer_list<int> kRotation = {
      TINYGLTF_COMPONENT_TYPE_FLOAT, TINYGLTF_COMPONENT_TYPE_BYTE, TINYGLTF_COMPONENT_TYPE_UNSIGNED_BYTE,
      TINYGLTF_COMPONENT_TYPE_SHORT, TINYGLTF_COMPONENT_TYPE_UNSIGNED_SHORT};
  for (size_t ai = 0; ai < model_.animations.size(); ++ai) {
    const tinygltf::Animation& anim = model_.animations[ai];
    for (size_t ci = 0; ci < anim.channels.size(); ++ci) {
      const tinygltf::AnimationChannel& ch = anim.channels[ci];
      std::string where = "animations[" + std::to_string(ai) + "].channels[" + std::to_string(ci) + "]";
      // Which of the node's T, R, S the channel drives; morph weights are noted.
      int slot = ch.target_path == "translation" ? 0
                 : ch.target_path == "rotation"  ? 1
                 : ch.target_path == "scale"     ? 2
                                                 : -1;
      if (slot < 0) {
        ignore(ch.target_path == "weights" ? "morph target weight animation"
                                           : "animation of " + ch.target_path);
        continue;
      }
      if (ch.target_node < 0) continue;  // glTF: a channel without a node targets an extension
      check_index(ch.target_node, model_.nodes, "node", where + ".target");
      check_index(ch.sampler, anim.samplers, "sampler", where);
      const tinygltf::AnimationSampler& s = anim.samplers[size_t(ch.sampler)];
      std::string sw = "animations[" + std::to_string(ai) + "].samplers[" + std::to_string(ch.sampler) + "]";
      KeyTrack track;
      track.width = slot == 1 ? 4 : 3;
      bool cubic = s.interpolation == "CUBICSPLINE";
      if (s.interpolation == "STEP")
        track.step = true;
      else if (!cubic && s.interpolation != "LINEAR" && !s.interpolation.empty())
        fail(sw + ".interpolation", "'" + s.interpolation + "' is not LINEAR, STEP or CUBICSPLINE");
      if (cubic) ignore("CUBICSPLINE tangents (interpolated linearly between the keys)");
      // Times and values, every one finite; rotations may be normalized integers.
      track.times = read(s.input, sw + ".input", TINYGLTF_TYPE_SCALAR, kTimes);
      std::vector<double> values =
          read(s.output, sw + ".output", slot == 1 ? TINYGLTF_TYPE_VEC4 : TINYGLTF_TYPE_VEC3,
               slot == 1 ? kRotation : kTimes);
      size_t keys = track.times.size(), w = size_t(track.width);
      if (keys == 0) fail(sw + ".input", "has no keys");
      if (values.size() != keys * w * (cubic ? 3 : 1))
        fail(sw + ".output",
             "has " + std::to_string(values.size() / w) + " values for " + std::to_string(keys) + " keys");
      for (size_t k = 1; k < keys; ++k)
        if (!(track.times[k] > track.times[k - 1]))
          fail(sw + ".input", "key times must increase (key " + std::to_string(k) + ")");
      if (cubic) {
        // Each key is (in-tangent, value, out-tangent): keep the values.
        for (size_t k = 0; k < keys; ++k)
          std::copy_n(values.begin() + long(w * (3 * k + 1)), w, values.begin() + long(w * k));
        values.resize(keys * w);
      }
      if (slot == 1)
        for (size_t k = 0; k < keys; ++k)
          if (!(values[4 * k] * values[4 * k] + values[4 * k + 1] * values[4 * k + 1] +
                    values[4 * k + 2] * values[4 * k + 2] + values[4 * k + 3] * values[4 * k + 3] >
                0))
            fail(sw + ".output",
                 "rotation key " + std::to_string(k) + " is not a rotation (zero quaternion)");
      track.values = std::move(values);
      // A second channel on the same property replaces the first, and is noted.
      auto& node_tracks = tracks_[ch.target_node];
      if (!node_tracks) node_tracks = std::make_shared<std::array<KeyTrack, 3>>();
      KeyTrack& target = (*node_tracks)[size_t(slot)];
      if (!target.empty()) ignore("animation channels overridden by a later one");
      target = std::move(track);
    }
  }
}

NodeTransform Loader::local_transform(int index) {
  const tinygltf::Node& n = model_.nodes[size_t(index)];
  std::string where = "nodes[" + std::to_string(index) + "]";
  NodeTransform t;
  auto finite = [&](const std::vector<double>& v, const char* key) {
    for (double d : v) check_finite(d, where + "." + key);
  };
  finite(n.matrix, "matrix");
  finite(n.translation, "translation");
  finite(n.rotation, "rotation");
  finite(n.scale, "scale");
  // Matrix or TRS, never both animated: glTF animates only TRS nodes.
  if (n.matrix.size() == 16) {
    // glTF matrices are column-major.
    for (int r = 0; r < 4; ++r)
      for (int c = 0; c < 4; ++c) t.fixed(r, c) = n.matrix[size_t(c * 4 + r)];
    if (t.fixed(3, 0) != 0 || t.fixed(3, 1) != 0 || t.fixed(3, 2) != 0 || t.fixed(3, 3) != 1)
      fail(where + ".matrix", "is not affine (last row must be 0 0 0 1)");
  } else if (!n.matrix.empty()) {
    fail(where + ".matrix", "must have 16 numbers");
  }
  if (n.translation.size() == 3) t.translation = {n.translation[0], n.translation[1], n.translation[2]};
  if (n.scale.size() == 3) t.scale = {n.scale[0], n.scale[1], n.scale[2]};
  if (n.rotation.size() == 4) {
    std::copy(n.rotation.begin(), n.rotation.end(), t.rotation.begin());
    double q2 = t.rotation[0] * t.rotation[0] + t.rotation[1] * t.rotation[1] +
                t.rotation[2] * t.rotation[2] + t.rotation[3] * t.rotation[3];
    if (!(q2 > 0)) fail(where + ".rotation", "is not a rotation (zero quaternion)");
  }
  auto it = tracks_.find(index);
  if (it != tracks_.end()) {
    if (n.matrix.size() == 16) fail(where, "is animated but has a matrix (glTF animates TRS nodes only)");
    t.animated = true;
    t.keys = it->second;
  }
  if (n.matrix.size() != 16)
    t.fixed = Mat4::translate(t.translation) *
              Mat4::quaternion(t.rotation[0], t.rotation[1], t.rotation[2], t.rotation[3]) *
              Mat4::scale(t.scale);
  return t;
}

void Loader::place(int index, const Mat4& world, const std::vector<int>& chain) {
  const tinygltf::Node& n = model_.nodes[size_t(index)];
  std::string where = "nodes[" + std::to_string(index) + "]";
  if (n.skin >= 0) ignore("skins");
  if (!n.weights.empty()) ignore("morph target weights");
  // Cameras are kept with their world transform, in walk order, for --camera.
  if (n.camera >= 0) {
    check_index(n.camera, model_.cameras, "camera", where + ".camera");
    const tinygltf::Camera& c = model_.cameras[size_t(n.camera)];
    if (c.type == "perspective") {
      cameras_.emplace_back(world, n.camera);
      for (int k : chain) camera_animated_ = camera_animated_ || tracks_.count(k);
    } else {
      ignore("orthographic cameras");
    }
  }
  // A light: placed by the node; glTF lights shine down the node's -Z.
  auto light = n.extensions.find("KHR_lights_punctual");
  if (light != n.extensions.end()) {
    const tinygltf::Value& v = light->second;
    if (!v.IsObject() || !v.Has("light") || !v.Get("light").IsInt())
      fail(where + ".extensions.KHR_lights_punctual", "needs an integer 'light'");
    int li = v.Get("light").GetNumberAsInt();
    check_index(li, model_.lights, "light", where + ".extensions.KHR_lights_punctual.light");
    const tinygltf::Light& gl = model_.lights[size_t(li)];
    std::string lw = "extensions.KHR_lights_punctual.lights[" + std::to_string(li) + "]";
    Light l;
    Vec3d color{1, 1, 1};
    if (gl.color.size() == 3)
      color = {gl.color[0], gl.color[1], gl.color[2]};
    else if (!gl.color.empty())
      fail(lw + ".color", "must have 3 numbers");
    check_finite(gl.intensity, lw + ".intensity");
    l.intensity = color * gl.intensity;
    check_rgb(l.intensity, path_, lw + ".intensity");
    if (gl.type == "directional") {
      l.type = Light::Type::directional;
      l.direction = world.vector({0, 0, -1});
    } else if (gl.type == "point" || gl.type == "spot") {
      l.position = world.point({0, 0, 0});
      if (gl.type == "spot") ignore("spot light cones (lit as point lights)");
    } else {
      fail(lw + ".type", "'" + gl.type + "' is not point, spot or directional");
    }
    if (gl.range > 0) ignore("light ranges");
    check_light(l, path_, lw);
    if (l.type == Light::Type::directional) l.direction = normalize(l.direction);
    if (scene_.lights.size() == kMaxLights)
      fail(lw, "too many lights (limit " + std::to_string(kMaxLights) + ")");
    scene_.lights.push_back(l);
  }
  if (n.mesh < 0) return;
  check_index(n.mesh, model_.meshes, "mesh", where + ".mesh");
  // Instances below an animated node carry their chain; others the fixed world transform.
  bool animated = false;
  for (int k : chain) animated = animated || tracks_.count(k);
  std::shared_ptr<std::vector<NodeTransform>> node_chain;
  if (animated) {
    // Neighbouring fixed nodes are composed into one.
    node_chain = std::make_shared<std::vector<NodeTransform>>();
    for (int k : chain) {
      NodeTransform t = local_transform(k);
      if (!t.animated && !node_chain->empty() && !node_chain->back().animated)
        node_chain->back().fixed = node_chain->back().fixed * t.fixed;
      else
        node_chain->push_back(std::move(t));
    }
  }
  // A visibility mask from the extras of the node or its nearest ancestor with one ({"mask": 3}).
  uint32_t mask = ~0u;
  for (auto k = chain.rbegin(); k != chain.rend(); ++k) {
    const tinygltf::Value& extras = model_.nodes[size_t(*k)].extras;
    if (!extras.IsObject() || !extras.Has("mask")) continue;
    const tinygltf::Value& m = extras.Get("mask");
    const std::string text = m.IsString() ? m.Get<std::string>() : "";
    const double number = m.IsNumber() ? m.GetNumberAsDouble() : 0;
    mask = parse_mask_value(m.IsString() ? &text : nullptr, m.IsNumber() ? &number : nullptr,
                            path_ + ": nodes[" + std::to_string(*k) + "].extras.mask");
    break;
  }
  for (const Part& part : parts_[size_t(n.mesh)]) {
    if (scene_.instances.size() == kMaxInstances)
      fail(where, "too many instances (limit " + std::to_string(kMaxInstances) + ")");
    Instance inst;
    inst.mesh = part.mesh;
    inst.world_from_object = world;
    inst.color = part.color;
    inst.mirror = part.mirror;
    inst.mask = mask;
    inst.node_chain = node_chain;
    check_transform(world, path_ + ": " + where);
    scene_.instances.push_back(std::move(inst));
  }
}

void Loader::walk(int index, const Mat4& parent, std::vector<int>& chain) {
  uint8_t& st = state_[size_t(index)];
  std::string where = "nodes[" + std::to_string(index) + "]";
  if (st == 1) fail(where, "is its own ancestor (the node graph has a cycle)");
  if (st == 2) fail(where, "has more than one parent (glTF nodes form trees)");
  if (chain.size() == kMaxNodeDepth)
    fail(where, "lies deeper than " + std::to_string(kMaxNodeDepth) + " nodes");
  // On the path while its subtree is walked; done afterwards.
  st = 1;
  chain.push_back(index);
  Mat4 world = parent * local_transform(index).at(0);
  place(index, world, chain);
  const tinygltf::Node& n = model_.nodes[size_t(index)];
  for (size_t c = 0; c < n.children.size(); ++c) {
    int child = n.children[c];
    check_index(child, model_.nodes, "node", where + ".children[" + std::to_string(c) + "]");
    walk(child, world, chain);
  }
  chain.pop_back();
  st = 2;
}

SceneDesc Loader::load(const CameraChoice& choice) {
  const int camera = choice.index;
  scene_.path = path_;
  check_extensions();
  load_animations();
  load_meshes();
  // Roots: the default scene's nodes (else scene 0; else every node without a parent).
  std::vector<int> roots;
  int scene_index = model_.defaultScene >= 0 ? model_.defaultScene : 0;
  if (!model_.scenes.empty()) {
    check_index(scene_index, model_.scenes, "scene", "scene");
    roots = model_.scenes[size_t(scene_index)].nodes;
    if (model_.scenes.size() > 1) ignore("scenes other than the default one", model_.scenes.size() - 1);
  } else {
    // No scene: every node that is no other node's child is a root.
    std::vector<bool> child(model_.nodes.size());
    for (const tinygltf::Node& n : model_.nodes)
      for (int c : n.children)
        if (c >= 0 && size_t(c) < child.size()) child[size_t(c)] = true;
    for (size_t i = 0; i < child.size(); ++i)
      if (!child[i]) roots.push_back(int(i));
  }
  state_.assign(model_.nodes.size(), 0);
  std::vector<int> chain;
  for (size_t r = 0; r < roots.size(); ++r) {
    check_index(roots[r], model_.nodes, "node", "scenes.nodes[" + std::to_string(r) + "]");
    walk(roots[r], Mat4{}, chain);
  }
  // A file that declares meshes must draw a triangle: points, lines and strips alone, or meshes
  // no node of the scene draws, are refused rather than loaded as an empty scene.
  if (!model_.meshes.empty() &&
      std::none_of(scene_.instances.begin(), scene_.instances.end(),
                   [&](const Instance& i) { return scene_.meshes[i.mesh].triangle_count() > 0; })) {
    std::string meshes =
        std::to_string(model_.meshes.size()) + (model_.meshes.size() == 1 ? " mesh" : " meshes");
    if (std::none_of(scene_.meshes.begin(), scene_.meshes.end(),
                     [](const Mesh& m) { return m.triangle_count() > 0; }))
      fail("meshes", "no triangles in the file's " + meshes +
                         " (clrt draws triangle lists; points, lines, strips and fans are left out)");
    fail(model_.scenes.empty() ? "nodes" : "scenes[" + std::to_string(scene_index) + "]",
         "no node draws a mesh with triangles (the file has " + meshes + ")");
  }
  if (!model_.skins.empty() &&
      std::none_of(ignored_.begin(), ignored_.end(), [](const auto& i) { return i.first == "skins"; }))
    ignore("skins", model_.skins.size());
  // Camera: the chosen perspective camera, else the bounds framed as for a bare .obj.
  Aabb bounds = scene_.world_bounds();
  scene_.camera_count = cameras_.size();
  // Without cameras, camera 0 is the framing one (as for the other scene kinds).
  if (camera > 0 && size_t(camera) >= std::max<size_t>(cameras_.size(), 1))
    throw Error(path_,
                choice.named(camera) + ": the scene has " +
                    (cameras_.empty() ? "no perspective camera (" + choice.named(0) + " frames the bounds)"
                                      : std::to_string(cameras_.size()) + " perspective camera" +
                                            (cameras_.size() == 1
                                                 ? " (" + choice.named(0) + ")"
                                                 : "s (0 .. " + std::to_string(cameras_.size() - 1) + ")")));
  if (cameras_.empty()) {
    scene_.camera = frame_bounds(bounds);
    scene_.camera_count = 1;
  } else {
    const auto& [world, ci] = cameras_[size_t(std::max(camera, 0))];
    const tinygltf::PerspectiveCamera& pc = model_.cameras[size_t(ci)].perspective;
    std::string cw = "cameras[" + std::to_string(ci) + "].perspective.yfov";
    check_finite(pc.yfov, cw);
    scene_.camera.eye = world.point({0, 0, 0});
    Vec3d forward = world.vector({0, 0, -1});
    if (!(length(forward) > 0))
      fail("cameras[" + std::to_string(ci) + "]", "its node's transform squashes the view direction");
    scene_.camera.target = scene_.camera.eye + normalize(forward);
    scene_.camera.up = world.vector({0, 1, 0});
    scene_.camera.fov_y = pc.yfov * 180 / M_PI;
    if (!(scene_.camera.fov_y > 0 && scene_.camera.fov_y < 180)) fail(cw, "must be in (0, pi)");
    check_camera(scene_.camera, path_);
    if (camera_animated_) ignore("camera animation (the camera stays where it is at t = 0)");
  }
  // Lights: the file's, else a bare .obj's default light; then the note of what was left out.
  if (scene_.lights.empty()) scene_.lights.push_back(default_light(bounds));
  if (!ignored_.empty()) {
    std::string note = path_ + ": ignored: ";
    for (size_t i = 0; i < ignored_.size(); ++i)
      note += (i ? ", " : "") + ignored_[i].first + " (" + std::to_string(ignored_[i].second) + ")";
    scene_.load_note = note;
  }
  return std::move(scene_);
}

/// Checks the GLB container (header, chunk lengths and types) before TinyGLTF reads it, for
/// messages that say what is wrong.
void check_glb(const std::string& d, const std::string& path) {
  if (d.size() < 20)
    throw Error(path, "GLB file of " + std::to_string(d.size()) +
                          " bytes is shorter than its 20-byte header (truncated?)");
  uint32_t version = le32(d, 4), length = le32(d, 8);
  if (version != 2) throw Error(path, "GLB version " + std::to_string(version) + " (clrt reads version 2)");
  if (length != d.size())
    throw Error(path, "GLB header says " + std::to_string(length) + " bytes, the file has " +
                          std::to_string(d.size()) + (length > d.size() ? " (truncated?)" : ""));
  // Chunks: JSON first, then an optional BIN; each length must fit the file.
  size_t at = 12;
  for (int chunk = 0; at < d.size(); ++chunk) {
    std::string which = "GLB chunk " + std::to_string(chunk);
    if (d.size() - at < 8) throw Error(path, which + ": header truncated at byte " + std::to_string(at));
    uint64_t len = le32(d, at), type = le32(d, at + 4);
    if (len > d.size() - at - 8)
      throw Error(path, which + ": length " + std::to_string(len) + " runs past the end of the file (" +
                            std::to_string(d.size() - at - 8) + " bytes left)");
    if (chunk == 0 && type != kChunkJson) throw Error(path, which + ": the first chunk must be JSON");
    if (chunk == 1 && type != kChunkBin) throw Error(path, which + ": the second chunk must be BIN");
    at += 8 + len;
  }
}

}  // namespace

SceneDesc parse_gltf(const std::string& data, const std::string& path, const CameraChoice& camera) {
  // GLB by its magic, whatever the suffix; TinyGLTF reads from memory and sees clrt's file
  // access for external buffers.
  bool binary = data.size() >= 4 && le32(data, 0) == kGlbMagic;
  if (binary) check_glb(data, path);
  // What TinyGLTF would skip or misread is refused first, by its JSON path.
  check_gltf_fields(binary ? std::string_view(data).substr(20, le32(data, 12)) : std::string_view(data),
                    binary, path);
  if (data.size() > size_t(UINT_MAX)) throw Error(path, "is too large for TinyGLTF (4 GiB)");
  tinygltf::TinyGLTF reader;
  FileAccess access;
  reader.SetFsCallbacks({&file_exists, &expand_path, &read_whole_file, &write_whole_file, &access});
  tinygltf::Model model;
  reader.SetImageLoader(&keep_image, &model);
  std::string err, warn, dir = parent_dir(path);
  bool ok = false;
  try {
    if (binary)
      ok = reader.LoadBinaryFromMemory(&model, &err, &warn,
                                       reinterpret_cast<const unsigned char*>(data.data()),
                                       unsigned(data.size()), dir);
    else
      ok = reader.LoadASCIIFromString(&model, &err, &warn, data.data(), unsigned(data.size()), dir);
  } catch (const std::exception& e) {
    throw Error(path, std::string("TinyGLTF failed: ") + e.what());
  }
  // TinyGLTF's first message line, with the reason a file could not be read.
  if (!ok) {
    std::string what = first_line(err.empty() ? warn : err);
    if (!access.error.empty()) what += " (" + access.error + ")";
    throw Error(path, what.empty() ? "TinyGLTF cannot read the file" : what);
  }
  return Loader(path, model, data.size()).load(camera);
}

SceneDesc load_gltf(const std::string& path, const CameraChoice& camera) {
  return parse_gltf(read_file(path, kMaxSceneBytes, Pipes::accepted, "a glTF file"), path, camera);
}

}  // namespace clrt
