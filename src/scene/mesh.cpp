#include "mesh.h"

#include <sys/stat.h>

#include <tiny_obj_loader.h>

#include <cerrno>
#include <cfloat>
#include <climits>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <sstream>
#include <streambuf>

#include "core/error.h"
#include "core/file_util.h"

namespace clrt {

Aabb Mesh::bounds() const {
  Aabb b;
  for (uint32_t i : indices) b.grow(positions[i]);
  return b;
}

namespace {

/// What the validating pass counted in an OBJ file.
struct ObjScan {
  std::vector<size_t> vertex_line;  ///< 1-based line of each `v`
  size_t normal_count = 0, texcoord_count = 0, face_count = 0, point_line_count = 0;
};

bool is_blank(char c) { return c == ' ' || c == '\t'; }
bool is_digit(char c) { return c >= '0' && c <= '9'; }

/// A decimal number as OBJ writers print it: [sign] digits [. digits] [e [sign] digits], with a
/// digit on at least one side of the point. tinyobjloader reads these as strtod does; anything
/// else (nan, inf, hex, words) it silently turns into 0.
bool is_decimal(const char* p, const char* e) {
  if (p < e && (*p == '+' || *p == '-')) ++p;
  size_t digits = 0;
  for (; p < e && is_digit(*p); ++p) ++digits;
  if (p < e && *p == '.')
    for (++p; p < e && is_digit(*p); ++p) ++digits;
  if (digits == 0) return false;
  if (p < e && (*p == 'e' || *p == 'E')) {
    if (++p < e && (*p == '+' || *p == '-')) ++p;
    const char* first = p;
    while (p < e && is_digit(*p)) ++p;
    if (p == first) return false;
  }
  return p == e;
}

/// Validating pass over OBJ text, run before tinyobjloader (2.0.0rc10). That loader accepts
/// much that is broken without a word: it turns nan, inf and other non-numbers into 0, wraps
/// indices past 2^31, drops quads with out-of-range corners and faces of fewer than three
/// corners, reads a truncated "v x y" as z = 0, and loses the first line after a UTF-8
/// byte-order mark. Its polygon triangulation is quadratic in the corner count. This pass
/// mirrors its tokenising (lines end at \n, \r\n or \r; fields split at spaces and tabs) and
/// rejects all of that with the file and line.
class ObjScanner {
 public:
  ObjScanner(const std::string& path, const std::string& name) : path_(path), name_(name) {}

  ObjScan scan(const char* begin, const char* end) {
    const char* p = begin;
    while (p < end) {
      ++line_;
      const char* first = p;
      for (; p < end && *p != '\n' && *p != '\r'; ++p) {
        unsigned char c = static_cast<unsigned char>(*p);
        if (c < 0x20 && c != '\t') {
          char buf[80];
          std::snprintf(buf, sizeof buf, "contains control byte 0x%02x: binary data, not OBJ text", c);
          fail(buf);
        }
      }
      scan_line(first, p);
      if (p < end && *p++ == '\r' && p < end && *p == '\n') ++p;
    }
    return std::move(scan_);
  }

 private:
  /// Largest polygon accepted: tinyobjloader's ear clipping is quadratic in the corner count
  /// (a convex 8000-gon takes 0.2 s, a megabyte-long face line minutes).
  static constexpr size_t kMaxFaceVertices = 4096;

  [[noreturn]] void fail(const std::string& what) const {
    throw Error(path_ + ":" + std::to_string(line_), what);
  }

  void scan_line(const char* p, const char* e) {
    while (p < e && is_blank(*p)) ++p;
    if (p == e || *p == '#') return;
    const char* k = p;
    while (k < e && !is_blank(*k)) ++k;
    std::string keyword(p, k);
    bool values = false;
    for (const char* q = k; q < e && !values; ++q) values = !is_blank(*q);
    if (keyword == "v") {
      vertex(k, e);
    } else if (keyword == "vn" || keyword == "vt" || keyword == "f") {
      if (!values) fail("'" + keyword + "' line without values (truncated file?)");
      if (keyword == "f")
        face(k, e);
      else if (keyword == "vn")
        scan_.normal_count++;
      else
        scan_.texcoord_count++;
    } else if (keyword == "l" || keyword == "p") {
      scan_.point_line_count++;
    }
  }

  /// Next blank-separated field in [p, e): sets [b, f) and returns false when there is none.
  static bool next_field(const char*& p, const char* e, const char*& b, const char*& f) {
    while (p < e && is_blank(*p)) ++p;
    if (p == e) return false;
    b = p;
    while (p < e && !is_blank(*p)) ++p;
    f = p;
    return true;
  }

  void vertex(const char* p, const char* e) {
    auto which = [&] {
      return "vertex " + std::to_string(scan_.vertex_line.size() + 1) + " of mesh '" + name_ + "'";
    };
    for (int axis = 0; axis < 3; ++axis) {
      const char *b, *f;
      if (!next_field(p, e, b, f))
        fail(which() + " has " + std::to_string(axis) + " coordinates, needs 3 (truncated file?)");
      if (is_decimal(b, f)) {
        double d = std::strtod(b, nullptr);
        if (!(std::fabs(d) <= FLT_MAX))
          fail(which() + " is not finite in single precision ('" + std::string(b, f) + "')");
        continue;
      }
      std::string field(b, f);
      char* stop = nullptr;
      double d = std::strtod(field.c_str(), &stop);
      if (stop == field.c_str() + field.size() && !std::isfinite(d))
        fail(which() + " is not finite ('" + field + "')");
      fail(which() + ": '" + field + "' is not a decimal number");
    }
    scan_.vertex_line.push_back(line_);
  }

  void face(const char* p, const char* e) {
    size_t corners = 0;
    const char *b, *f;
    while (next_field(p, e, b, f)) {
      if (++corners > kMaxFaceVertices)
        fail("face has more than " + std::to_string(kMaxFaceVertices) + " corners");
      corner(b, f);
    }
    if (corners < 3)
      fail("face has " + std::to_string(corners) + " corners, needs at least 3 (truncated file?)");
    scan_.face_count++;
  }

  /// One face corner: v, v/vt, v//vn or v/vt/vn.
  void corner(const char* b, const char* e) {
    const char* part[3][2];
    int parts = 0;
    for (const char* p = b;; ++p) {
      const char* q = p;
      while (q < e && *q != '/') ++q;
      if (parts == 3) fail("bad face corner '" + std::string(b, e) + "'");
      part[parts][0] = p;
      part[parts][1] = q;
      ++parts;
      if (q == e) break;
      p = q;
    }
    auto empty = [&](int i) { return part[i][0] == part[i][1]; };
    if (empty(0) || (parts == 2 && empty(1)) || (parts == 3 && empty(2)))
      fail("bad face corner '" + std::string(b, e) + "'");
    resolve(part[0][0], part[0][1], scan_.vertex_line.size(), "vertex", "vertices");
    if (parts >= 2 && !empty(1))
      resolve(part[1][0], part[1][1], scan_.texcoord_count, "texture coordinate", "texture coordinates");
    if (parts == 3) resolve(part[2][0], part[2][1], scan_.normal_count, "normal", "normals");
  }

  /// Checks a 1-based (or negative: relative to the end of the list so far) OBJ index.
  void resolve(const char* b, const char* e, size_t defined, const char* kind, const char* kinds) {
    const char* p = b;
    bool negative = p < e && *p == '-';
    if (p < e && (*p == '+' || *p == '-')) ++p;
    long long v = 0;
    for (const char* q = p; q < e; ++q) {
      if (!is_digit(*q)) v = -1;
      if (v >= 0 && v <= INT_MAX) v = 10 * v + (*q - '0');
    }
    if (p == e || v < 0) fail("bad " + std::string(kind) + " index '" + std::string(b, e) + "'");
    if (v == 0) fail("face refers to " + std::string(kind) + " 0; OBJ indices start at 1");
    if (v <= INT_MAX && size_t(v) <= defined) return;
    std::string so_far = defined == 0 ? std::string("no ") + kinds + " are"
                                      : "only " + std::to_string(defined) + " " +
                                            (defined == 1 ? kind : kinds) + (defined == 1 ? " is" : " are");
    so_far += " defined before this line";
    fail("face refers to " + std::string(kind) + " " + std::string(b, e) +
         (negative ? ", which reaches before the first one (" + so_far + ")" : ", but " + so_far));
  }

  std::string path_, name_;
  size_t line_ = 0;
  ObjScan scan_;
};

/// A read-only stream buffer over text in memory, so tinyobjloader reads it without a copy.
class MemoryBuffer : public std::streambuf {
 public:
  MemoryBuffer(const char* begin, const char* end) {
    char* b = const_cast<char*>(begin);
    setg(b, b, const_cast<char*>(end));
  }
};

/// Reads mtllib files relative to the OBJ's directory. (tinyobjloader's own reader treats ':'
/// in the directory as a search-path separator.) A missing file leaves the default material;
/// anything else that is not a readable regular file of at most kMaxMtlBytes (a device such
/// as /dev/zero, a directory, a FIFO, a huge file) is an error naming the OBJ and the MTL file,
/// thrown from load_obj once tinyobjloader returns.
class MtlReader : public tinyobj::MaterialReader {
 public:
  MtlReader(std::string obj, std::string dir) : obj_(std::move(obj)), dir_(std::move(dir)) {}
  bool operator()(const std::string& mtl, std::vector<tinyobj::material_t>* materials,
                  std::map<std::string, int>* by_name, std::string* warn, std::string* err) override {
    if (!error_.empty()) return false;
    std::string path = join_path(dir_, mtl);
    struct stat st;
    if (lstat(path.c_str(), &st) != 0 && errno == ENOENT) return false;  // missing: accepted
    if (stat(path.c_str(), &st) != 0 && errno == ENOENT) return false;   // dangling link: missing too
    std::string text;
    try {
      text = read_file(path, kMaxMtlBytes, Pipes::refused, "an MTL file");
      text.erase(0, text_start(text, path));
    } catch (const Error& e) {
      error_ = std::string("mtllib ") + e.what();
      return false;
    }
    MemoryBuffer buffer(text.data(), text.data() + text.size());
    std::istream in(&buffer);
    tinyobj::LoadMtl(by_name, materials, &in, warn, err);
    return true;
  }
  /// Throws the error the reader met, if any.
  void rethrow() const {
    if (!error_.empty()) throw Error(obj_, error_);
  }

 private:
  std::string obj_, dir_, error_;
};

std::string one_line(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r')) s.pop_back();
  for (char& c : s)
    if (c == '\n' || c == '\r') c = ' ';
  return s;
}

}  // namespace

Mesh load_obj(const std::string& path, const std::string& name) {
  std::string text = read_file(path);
  const char* begin = text.data() + text_start(text, path);
  const char* end = text.data() + text.size();
  ObjScan scan = ObjScanner(path, name).scan(begin, end);
  if (scan.face_count == 0) {
    if (begin == end) throw Error(path, "is empty");
    std::string what = "has no faces (" + std::to_string(scan.vertex_line.size()) + " vertices";
    if (scan.point_line_count > 0)
      what += ", " + std::to_string(scan.point_line_count) +
              (scan.point_line_count == 1 ? " point/line element" : " point/line elements") +
              ", which clrt does not render";
    throw Error(path, what + ")");
  }
  MemoryBuffer buffer(begin, end);
  std::istream in(&buffer);
  MtlReader mtl_reader(path, parent_dir(path));
  tinyobj::attrib_t attrib;
  std::vector<tinyobj::shape_t> shapes;
  std::vector<tinyobj::material_t> materials;
  std::string warn, err;
  bool loaded = tinyobj::LoadObj(&attrib, &shapes, &materials, &warn, &err, &in, &mtl_reader, true, false);
  mtl_reader.rethrow();
  if (!loaded) throw Error(path, err.empty() ? "cannot parse OBJ" : one_line(err));
  std::string().swap(text);  // free the file's text before the mesh arrays are built
  Mesh mesh;
  mesh.name = name;
  mesh.file = path;
  size_t vertex_count = attrib.vertices.size() / 3;
  if (vertex_count != scan.vertex_line.size())
    throw Error(path, "tinyobjloader read " + std::to_string(vertex_count) + " vertices where the file has " +
                          std::to_string(scan.vertex_line.size()));
  mesh.positions.resize(vertex_count);
  for (size_t i = 0; i < vertex_count; ++i) {
    Vec3 p{attrib.vertices[3 * i], attrib.vertices[3 * i + 1], attrib.vertices[3 * i + 2]};
    if (!finite(p))
      throw Error(path + ":" + std::to_string(scan.vertex_line[i]),
                  "vertex " + std::to_string(i + 1) + " of mesh '" + name + "' is not finite");
    mesh.positions[i] = p;
  }
  size_t normal_count = attrib.normals.size() / 3, uv_count = attrib.texcoords.size() / 2;
  bool all_normals = true, all_uvs = true;
  for (const tinyobj::shape_t& shape : shapes) {
    const tinyobj::mesh_t& m = shape.mesh;
    for (size_t c = 0; c < m.indices.size(); ++c) {
      const tinyobj::index_t& idx = m.indices[c];
      if (idx.vertex_index < 0 || size_t(idx.vertex_index) >= vertex_count)
        throw Error(path, "tinyobjloader produced vertex index " + std::to_string(idx.vertex_index) +
                              " for a file of " + std::to_string(vertex_count) + " vertices");
      if (idx.normal_index < 0 || size_t(idx.normal_index) >= normal_count) all_normals = false;
      if (idx.texcoord_index < 0 || size_t(idx.texcoord_index) >= uv_count) all_uvs = false;
    }
  }
  for (const tinyobj::shape_t& shape : shapes) {
    for (const tinyobj::index_t& idx : shape.mesh.indices) {
      mesh.indices.push_back(uint32_t(idx.vertex_index));
      if (all_normals) {
        Vec3 n{attrib.normals[3 * idx.normal_index], attrib.normals[3 * idx.normal_index + 1],
               attrib.normals[3 * idx.normal_index + 2]};
        mesh.corner_normals.push_back(finite(n) ? n : Vec3{0, 0, 0});
      }
      if (all_uvs) {
        mesh.corner_uvs.push_back(attrib.texcoords[2 * idx.texcoord_index]);
        mesh.corner_uvs.push_back(attrib.texcoords[2 * idx.texcoord_index + 1]);
      }
    }
  }
  if (mesh.indices.size() % 3 != 0) throw Error(path, "tinyobjloader returned a face that is not a triangle");
  if (mesh.indices.empty())
    throw Error(path, "no triangles: tinyobjloader could not triangulate any of its " +
                          std::to_string(scan.face_count) + " polygons");
  for (const tinyobj::material_t& mat : materials) {
    if (!mat.diffuse_texname.empty()) {
      mesh.diffuse_texture = join_path(parent_dir(path), mat.diffuse_texname);
      try {
        check_readable(mesh.diffuse_texture, Pipes::refused);
      } catch (const Error& e) {
        throw Error(path, "material '" + mat.name + "' names texture " + e.what());
      }
      break;
    }
  }
  return mesh;
}

void save_obj(const Mesh& mesh, const std::string& path) {
  std::ostringstream out;
  out.precision(9);
  for (const Vec3& p : mesh.positions) out << "v " << p.x << ' ' << p.y << ' ' << p.z << '\n';
  for (size_t t = 0; t < mesh.triangle_count(); ++t)
    out << "f " << mesh.indices[3 * t] + 1 << ' ' << mesh.indices[3 * t + 1] + 1 << ' '
        << mesh.indices[3 * t + 2] + 1 << '\n';
  write_file_atomic(path, out.str());
}

}  // namespace clrt
