// The clrt command line on bad input: every bad scene, mesh, ray file or output path ends in
// exit status 1 and exactly one line on stderr naming the file, and leaves no output behind;
// a bad command line (usage error) ends in status 2 and one line. Output images in the format
// of their extension.
#include <doctest/doctest.h>
#include <stb/stb_image.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <cctype>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "world/world.h"
#include "cli_util.h"
#include "core/file_util.h"
#include "mesh_gen.h"
#include "oracle.h"
#include "render/render.h"
#include "rt_types.h"
#include "scene/scene.h"
#include "trace/host_tracer.h"
#include <clrt/clrt.h>

using namespace std::string_literals;
using namespace clrt::test;

namespace {

const std::string kCorpus = std::string(CLRT_SOURCE_DIR) + "/tests/corpus/";

/// Two valid rays (32-byte records: origin, tmin, direction, tmax) towards the z = 0 plane.
std::string two_rays() {
  const float rays[16] = {0.25f, 0.25f, 1, 0, 0, 0, -1, 1e30f, 5, 5, 1, 0, 0, 0, -1, 1e30f};
  return std::string(reinterpret_cast<const char*>(rays), sizeof rays);
}

/// A run() prefix (through env(1)) that kills clrt after 20 s: for inputs that used to hang
/// (a FIFO, /dev/zero), so a regression fails the test (status 124) instead of hanging ctest.
const std::string kTimeLimit = "timeout 20";

/// The mode of path as lstat sees it (0 when it does not exist): never opens it.
mode_t lmode(const std::string& path) {
  struct stat st;
  return lstat(path.c_str(), &st) == 0 ? st.st_mode : 0;
}

/// Runs info, render and trace on `input` and checks each refuses it and writes nothing: after
/// the run the output directory holds only what it held before (the rays file).
void check_all_commands_refuse(const std::string& input, const std::string& names,
                               const std::vector<std::string>& also = {}, const std::string& env = "") {
  TempDir dir("clrt_test_cli");
  std::string rays = dir.write("rays.bin", two_rays());
  std::string png = dir.path() + "/out.png", hits = dir.path() + "/hits.bin";
  check_refused(run(dir, {"info", input}, env), names, also);
  check_refused(
      run(dir, {"render", input, "-o", png, "--width", "8", "--height", "8", "--device", "host"}, env), names,
      also);
  check_refused(run(dir, {"trace", input, "--rays", rays, "--hits", hits, "--device", "host"}, env), names,
                also);
  CHECK_MESSAGE(
      dir.list() == std::vector<std::string>{"rays.bin"},
      input << ": the output directory holds more than the rays afterwards: " << [&] {
        std::string s;
        for (const std::string& n : dir.list()) s += n + " ";
        return s;
      }());
}

}  // namespace

TEST_CASE("cli: the bad scenes of tests/corpus are refused with one line naming the file") {
  // File, and what the line must also say.
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"syntax_error.json", {"line 3, column"}},
      {"unknown_key.json", {"'bogus'"}},
      {"wrong_type.json", {"instances[0].translate"}},
      {"missing_mesh_file.json", {"meshes[0].file", "does_not_exist.obj"}},
      {"unknown_mesh.json", {"instances[0].mesh", "teapot"}},
      {"singular_matrix.json", {"instances[0].matrix", "singular"}},
      {"number_overflow.json", {"instances[0].translate", "1e400", "line 3"}},
      {"duplicate_key.json", {"instances[0].scale", "duplicate"}},
      {"bad_frame_pattern.json", {"meshes[0].frames"}},
      {"bad_mesh.json", {"meshes[0].file", "out_of_range.obj:6"}},
      {"not_an_object.json", {"top level"}},
      {"empty.json", {"line 1, column 1"}},
      {"bad_mask.json", {"instances[0].mask", "0..4294967295"}},
      {"bad_mask_hex.json", {"instances[0].mask", "'0xfffffffff'"}},
  };
  for (const auto& [file, also] : cases) check_all_commands_refuse(kCorpus + file, kCorpus + file, also);
}

TEST_CASE("cli: the bad meshes of tests/corpus are refused with one line naming the file") {
  // File, and what the line must also say. Decisions (see test_scene.cpp for tinyobjloader's
  // own behaviour on each): points- or lines-only files and empty files are errors, not empty
  // meshes; forward references are errors; a missing texture is an error.
  const std::vector<std::pair<std::string, std::vector<std::string>>> cases = {
      {"truncated_face.obj", {":7", "2 corners"}},
      {"truncated_vertex.obj", {":4", "2 coordinates"}},
      {"out_of_range.obj", {":6", "vertex 9"}},
      {"quad_out_of_range.obj", {":6", "vertex 9"}},
      {"negative_out_of_range.obj", {":6", "vertex -7"}},
      {"zero_index.obj", {":6", "vertex 0"}},
      {"wrapping_index.obj", {":6", "4294967297"}},
      {"forward_reference.obj", {":4", "vertex 3"}},
      {"points_only.obj", {"no faces"}},
      {"lines_only.obj", {"no faces"}},
      {"nan_vertex.obj", {":3", "not finite", "mesh 'mesh'"}},
      {"float_overflow_vertex.obj", {":3", "single precision"}},
      {"missing_texture.obj", {"does_not_exist.png"}},
      {"empty.obj", {"is empty"}},
  };
  for (const auto& [file, also] : cases) {
    std::vector<std::string> parts = also;
    for (std::string& p : parts)
      if (p[0] == ':') p = kCorpus + file + p;
    check_all_commands_refuse(kCorpus + file, kCorpus + file, parts);
  }
}

TEST_CASE("cli: the bad glTF files of tests/corpus are refused with one line naming the JSON path") {
  // File, and what the line must also say. Each file says what is wrong in asset.generator; all
  // but the last two loaded before (TinyGLTF read the bad value as absent, or wrapped it).
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"gltf_primitives_object.gltf", "meshes[0].primitives: not an array"},
      {"gltf_node_mesh_string.gltf", "nodes[0].mesh: not an integer"},
      {"gltf_index_wraps.gltf", "nodes[0].mesh: 4294967296 is not an index"},
      {"gltf_matrix_and_trs.gltf", "nodes[0]: has both a matrix and translation, rotation or scale"},
      {"gltf_accessor_view_string.gltf", "accessors[0].bufferView: not an integer"},
      {"gltf_view_offset_negative.gltf", "bufferViews[1].byteOffset: -48 is negative"},
      {"gltf_lines_only.gltf", "meshes: no triangles in the file's 1 mesh"},
      {"gltf_unplaced_mesh.gltf", "scenes[0]: no node draws a mesh with triangles"},
      {"gltf_buffers_object.gltf", "buffers: not an array"},
      {"gltf_image_uri_number.gltf", "images[0].uri: not a string"},
  };
  for (const auto& [file, what] : cases) check_all_commands_refuse(kCorpus + file, kCorpus + file, {what});
  // Every bad glTF of the corpus is listed above.
  for (const auto& entry : std::filesystem::directory_iterator(kCorpus)) {
    std::string name = entry.path().filename().string();
    if (entry.path().extension() != ".gltf" || name.rfind("ok_", 0) == 0) continue;
    CHECK_MESSAGE(std::any_of(cases.begin(), cases.end(), [&](const auto& c) { return c.first == name; }),
                  name << " is in tests/corpus but not in this test");
  }
}

TEST_CASE("cli: generated bad meshes (binary, UTF-16, a megabyte line) are refused") {
  TempDir gen("clrt_test_cli");
  std::mt19937 rng(2024);
  std::string garbage(8192, '\0');
  for (char& c : garbage) c = char(rng() & 0xFF);
  std::string triangle = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n", utf16 = "\xFF\xFE";
  for (char c : triangle) utf16 += std::string{c, '\0'};
  std::string mega = "v 0 0 0\nv 1 0 0\nv 0 1 0\nf";
  while (mega.size() < (1u << 20)) mega += " 1 2 3";
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"garbage.obj", garbage},
      {"utf16.obj", utf16},
      {"megaline.obj", mega + "\n"},
      {"utf16.json", "\xFF\xFE{\0}\0"s},
  };
  for (const auto& [name, data] : cases) {
    std::string path = gen.write(name, data);
    check_all_commands_refuse(path, path);
  }
}

TEST_CASE("cli: truncated and corrupt .clrt files are refused with one line naming the file") {
  TempDir gen("clrt_test_cli");
  std::string good_path = gen.path() + "/good.clrt";
  Result built = run(gen, {"build", kCorpus + "ok_relative_indices.obj", "-o", good_path});
  REQUIRE_MESSAGE(built.status == 0, built.command << ": exit status " << built.status << ", stderr: " << built.err);
  std::string good = clrt::read_file(good_path);
  REQUIRE(good.size() > 100);
  // The intact file is accepted, so the refusals below are about the damage.
  Result ok = run(gen, {"info", good_path});
  CHECK_MESSAGE(ok.status == 0, ok.command << ": exit status " << ok.status << ", stderr: " << ok.err);
  std::string flipped = good;
  flipped[good.size() - 5] ^= 0x40;
  const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> cases = {
      {"truncated.clrt", good.substr(0, good.size() - 7), {"truncated"}},
      {"cut_header.clrt", good.substr(0, 30), {"too short"}},
      {"bad_checksum.clrt", flipped, {"checksum"}},
  };
  for (const auto& [name, data, also] : cases) {
    std::string path = gen.write(name, data);
    check_all_commands_refuse(path, path, also);
  }
}

TEST_CASE("cli: the accepted oddities of tests/corpus load") {
  TempDir dir("clrt_test_cli");
  for (const char* file : {"ok_relative_indices.obj", "ok_missing_mtl.obj", "ok_unread_fields.gltf"}) {
    Result r = run(dir, {"info", kCorpus + file});
    INFO("command: " << r.command);
    CHECK_MESSAGE(r.status == 0, std::string(file) << ": exit status " << r.status << ", stderr: " << r.err);
    CHECK_MESSAGE(r.err.empty(), std::string(file) << ": stderr is not empty: " << r.err);
  }
}

TEST_CASE("cli: unwritable output paths are refused with one line and leave nothing") {
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::string rays = dir.write("rays.bin", two_rays());
  std::filesystem::create_directories(dir.path() + "/a_dir");
  auto render_to = [&](const std::string& out) {
    return run(dir, {"render", mesh, "-o", out, "--width", "8", "--height", "8", "--device", "host"});
  };
  check_refused(render_to("/nonexistent/dir/x.png"), "/nonexistent/dir/x.png");
  check_refused(render_to(dir.path() + "/a_dir"), dir.path() + "/a_dir", {"directory"});
  check_refused(render_to(dir.path() + "/a_dir/"), dir.path() + "/a_dir/", {"directory"});
  check_refused(
      run(dir, {"trace", mesh, "--rays", rays, "--hits", "/nonexistent/dir/h.bin", "--device", "host"}),
      "/nonexistent/dir/h.bin");
  check_refused(
      run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/a_dir", "--device", "host"}),
      dir.path() + "/a_dir");
  CHECK_MESSAGE(dir.list() == (std::vector<std::string>{"a_dir", "rays.bin"}),
                "files were left in " << dir.path());
  CHECK_MESSAGE(dir.list("/a_dir").empty(), "files were left in " << dir.path() << "/a_dir");
  // The same commands with a writable output succeed, so the refusals above are about the path.
  Result ok = render_to(dir.path() + "/ok.png");
  CHECK_MESSAGE(ok.status == 0, ok.command << ": exit status " << ok.status << ", stderr: " << ok.err);
  CHECK_MESSAGE(dir.list() == (std::vector<std::string>{"a_dir", "ok.png", "rays.bin"}),
                "the render left other files than ok.png in " << dir.path());
  ok = run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/h.bin", "--device", "host"});
  CHECK_MESSAGE(ok.status == 0, ok.command << ": exit status " << ok.status << ", stderr: " << ok.err);
  CHECK_MESSAGE(std::filesystem::file_size(dir.path() + "/h.bin") == 40, "two hits are 40 bytes");
}

TEST_CASE("cli: an output that is a symbolic link writes the link's target and keeps the link") {
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::filesystem::create_directories(dir.path() + "/links");
  std::filesystem::create_directories(dir.path() + "/out");
  std::string target = dir.write("out/image.png", "old contents");
  // Relative link targets are relative to the link's directory, not to clrt's working directory.
  std::string link = dir.path() + "/links/image.png";
  std::filesystem::create_symlink("../out/image.png", link);
  // A link to a link, and a dangling link whose target's directory exists: created through.
  std::string chain = dir.path() + "/links/chain.png";
  std::filesystem::create_symlink("image.png", chain);
  std::string dangling = dir.path() + "/links/new.png";
  std::filesystem::create_symlink(dir.path() + "/out/new.png", dangling);
  auto render_to = [&](const std::string& out) {
    return run(dir, {"render", mesh, "-o", out, "--width", "8", "--height", "8", "--device", "host"});
  };
  for (const std::string& out : {link, chain, dangling}) {
    Result r = render_to(out);
    INFO("command: " << r.command);
    CHECK_MESSAGE(r.status == 0, "exit status " << r.status << ", stderr: " << r.err);
    CHECK_MESSAGE(S_ISLNK(lmode(out)), out << " is no longer a symbolic link");
  }
  CHECK_MESSAGE(slurp(target).rfind("\x89PNG", 0) == 0, "the link's target was not written as a PNG");
  CHECK_MESSAGE(slurp(dir.path() + "/out/new.png").rfind("\x89PNG", 0) == 0,
                "the dangling link's target was not created as a PNG");
  CHECK_MESSAGE(S_ISREG(lmode(target)), target << " is not a regular file");
  CHECK_MESSAGE(dir.list("/links") == (std::vector<std::string>{"chain.png", "image.png", "new.png"}),
                "files were left next to the links");
  CHECK_MESSAGE(dir.list("/out") == (std::vector<std::string>{"image.png", "new.png"}),
                "files were left next to the targets");
  // The same through the hits writer.
  std::string rays = dir.write("rays.bin", two_rays());
  std::string hits = dir.write("out/hits.bin", "old");
  std::filesystem::create_symlink(hits, dir.path() + "/links/hits.bin");
  Result r = run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/links/hits.bin", "--device", "host"});
  CHECK_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
  CHECK(S_ISLNK(lmode(dir.path() + "/links/hits.bin")));
  CHECK_MESSAGE(std::filesystem::file_size(hits) == 40, "two hits are 40 bytes");
  // A link into a directory that does not exist is refused naming the link.
  std::string nowhere = dir.path() + "/links/nowhere.png";
  std::filesystem::create_symlink(dir.path() + "/missing_dir/x.png", nowhere);
  check_refused(render_to(nowhere), nowhere, {"missing_dir"});
}

TEST_CASE("cli: outputs that are FIFOs, directories or devices are refused by every writer, without blocking") {
  // Nothing here opens the FIFO: a writer that did would block (hence kTimeLimit), and one that
  // renamed over it would replace it, which the lmode checks catch.
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::string rays = dir.write("rays.bin", two_rays());
  std::string fifo = dir.path() + "/fifo";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  std::filesystem::create_directories(dir.path() + "/a_dir");
  std::string dir_link = dir.path() + "/dir_link";
  std::filesystem::create_symlink(dir.path() + "/a_dir", dir_link);
  std::string fifo_link = dir.path() + "/fifo_link";
  std::filesystem::create_symlink("fifo", fifo_link);
  std::vector<std::pair<std::string, std::string>> outputs = {
      {fifo, "FIFO"}, {fifo_link, "FIFO"}, {dir.path() + "/a_dir", "directory"}, {dir_link, "directory"}};
  // A character device like /dev/full, made here (as root) so that no real device is at risk.
  std::string device = dir.path() + "/full";
  if (mknod(device.c_str(), S_IFCHR | 0600, makedev(1, 7)) == 0)
    outputs.push_back({device, "character device, not a regular file"});
  else
    MESSAGE("mknod failed (not root?): the character-device output is not checked");
  auto writers = [&](const std::string& out) -> std::vector<std::vector<std::string>> {
    return {{"render", mesh, "-o", out, "--width", "8", "--height", "8", "--device", "host"},
            {"trace", mesh, "--rays", rays, "--hits", out, "--device", "host"},
            {"trace", mesh, "--rays", rays, "--hits", out, "--occlusion", "--device", "host"},
            {"rays", mesh, "-o", out, "--width", "4", "--height", "4"},
            {"rays", mesh, "-o", out, "--width", "4", "--height", "4", "--kind", "diffuse"},
            {"build", mesh, "-o", out},
            {"bench", mesh, "--device", "none", "--no-embree", "--width", "8", "--height", "8", "--reps", "1",
             "--json", out}};
  };
  for (const auto& entry : outputs) {
    // Named copies, not structured bindings: doctest's macros capture them in lambdas, which
    // C++17 does not allow for bindings (clang refuses; GCC accepts as an extension).
    const std::string out = entry.first, what = entry.second;
    mode_t before = lmode(out);
    for (const std::vector<std::string>& args : writers(out)) {
      Result r = run(dir, args, kTimeLimit);
      check_refused(r, out, {what});
      CHECK_MESSAGE(lmode(out) == before, out << " was replaced by clrt " << args[0]);
      // Refused before the work: nothing on stdout (no device line, no bench table).
      CHECK_MESSAGE(r.out.empty(), "clrt " << args[0] << " worked before refusing " << out << ": " << r.out);
    }
  }
  CHECK_MESSAGE(S_ISFIFO(lmode(fifo)), "the FIFO was replaced");
  CHECK_MESSAGE(dir.list("/a_dir").empty(), "files were left in the directory");
  std::vector<std::string> expected = {"a_dir", "dir_link", "fifo", "fifo_link", "rays.bin"};
  if (S_ISCHR(lmode(device))) expected.insert(expected.begin() + 4, "full");
  CHECK_MESSAGE(dir.list() == expected, "files were left in " << dir.path());
}

TEST_CASE("cli: an mtllib or texture that is a device, directory, FIFO or huge file is refused in one line") {
  TempDir dir("clrt_test_cli");
  const std::string square = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nvt 0 0\nvt 1 0\nvt 1 1\nvt 0 1\n";
  const std::string faces = "usemtl m\nf 1/1 2/2 3/3\nf 1/1 3/3 4/4\n";
  std::filesystem::create_directories(dir.path() + "/a_dir.mtl");
  std::string fifo = dir.path() + "/fifo.mtl";
  REQUIRE(mkfifo(fifo.c_str(), 0600) == 0);
  // Sparse: 65 MiB by its size, nothing on disk.
  std::string huge = dir.write("huge.mtl", "newmtl m\n");
  std::filesystem::resize_file(huge, (size_t(65) << 20));
  dir.write("zero_texture.mtl", "newmtl m\nmap_Kd /dev/zero\n");
  dir.write("dir_texture.mtl", "newmtl m\nmap_Kd a_dir.mtl\n");
  dir.write("fifo_texture.mtl", "newmtl m\nmap_Kd fifo.mtl\n");
  // OBJ name, its mtllib, and what the line must also say.
  const std::vector<std::tuple<std::string, std::string, std::vector<std::string>>> cases = {
      {"zero.obj", "/dev/zero", {"/dev/zero", "character device"}},
      {"dir.obj", "a_dir.mtl", {dir.path() + "/a_dir.mtl", "directory"}},
      {"fifo.obj", "fifo.mtl", {fifo, "FIFO"}},
      {"huge.obj", "huge.mtl", {huge, "64 MiB", "MTL"}},
      {"zero_texture.obj", "zero_texture.mtl", {"texture /dev/zero", "character device"}},
      {"dir_texture.obj", "dir_texture.mtl", {"texture " + dir.path() + "/a_dir.mtl", "directory"}},
      {"fifo_texture.obj", "fifo_texture.mtl", {"texture " + fifo, "FIFO"}},
  };
  for (const auto& [name, mtl, also] : cases) {
    std::string obj = dir.write(name, "mtllib " + mtl + "\n" + square + faces);
    check_all_commands_refuse(obj, obj, also, kTimeLimit);
  }
  CHECK_MESSAGE(S_ISFIFO(lmode(fifo)), "the FIFO was replaced");
  // The same OBJ with a real MTL file and texture loads, so the refusals are about the files.
  dir.write("ok.mtl", "newmtl m\nmap_Kd ok.ppm\n");
  dir.write("ok.ppm", "P6\n1 1\n255\n\xC8\x64\x32");
  std::string ok = dir.write("ok.obj", "mtllib ok.mtl\n" + square + faces);
  std::string png = dir.path() + "/ok.png";
  Result r = run(dir, {"render", ok, "-o", png, "--width", "8", "--height", "8", "--device", "host"}, kTimeLimit);
  CHECK_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
  CHECK(slurp(png).rfind("\x89PNG", 0) == 0);
}

TEST_CASE("cli: trace --query all and count write what Device::all and count give, and a bad --mask is refused") {
  TempDir dir("clrt_test_cli");
  using namespace clrt;
  const std::string mesh = clrt::test::cached_mesh("bunny.obj");
  Scene scene = Scene::load(mesh);
  std::vector<Ray> rays = camera_rays(scene, 64, 48);
  const std::string rays_path = dir.path() + "/rays.bin";
  write_ray_file(rays_path, rays.data(), rays.size());
  Device device("host");
  AllHits want;
  device.all(scene, rays.data(), rays.size(), want, SIZE_MAX, RayMasks{nullptr, 1u});
  const std::string all = dir.path() + "/all.bin", count = dir.path() + "/count.bin";
  Result r = run(dir, {"trace", mesh, "--rays", rays_path, "--hits", all, "--query", "all", "--device", "host",
                       "--mask", "0x1"});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string bytes = slurp(all);
  REQUIRE(bytes.size() == 24 * want.hits.size());
  REQUIRE(!want.hits.empty());
  size_t wrong = 0;
  for (size_t r2 = 0; r2 < rays.size(); ++r2)
    for (uint64_t k = want.first[r2]; k < want.first[r2 + 1]; ++k) {
      uint32_t ray;
      std::memcpy(&ray, &bytes[24 * k], 4);
      wrong += ray != r2 || std::memcmp(&bytes[24 * k + 4], &want.hits[k], sizeof(Hit)) != 0;
    }
  CHECK(wrong == 0);
  r = run(dir, {"trace", mesh, "--rays", rays_path, "--hits", count, "--query", "count", "--device", "host"});
  REQUIRE_MESSAGE(r.status == 0, r.err);
  const std::string c = slurp(count);
  REQUIRE(c.size() == 4 * rays.size());
  CHECK(std::memcmp(c.data(), want.counts.data(), c.size()) == 0);
  const std::string hits = dir.path() + "/hits.bin";
  check_refused(run(dir, {"trace", mesh, "--rays", rays_path, "--hits", hits, "--mask", "0x1g"}), "--mask", {"'0x1g'"});
  CHECK(!std::filesystem::exists(hits));
}

TEST_CASE("cli: corrupt and missing ray files are refused with one line") {
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::string hits = dir.path() + "/hits.bin";
  std::string odd = dir.write("odd.bin", two_rays() + "x");
  check_refused(run(dir, {"trace", mesh, "--rays", odd, "--hits", hits, "--device", "host"}), odd,
                {"65", "32"});
  check_refused(run(dir, {"trace", mesh, "--rays", odd, "--hits", hits, "--occlusion", "--device", "host"}),
                odd);
  std::string missing = dir.path() + "/missing.bin";
  check_refused(run(dir, {"trace", mesh, "--rays", missing, "--hits", hits, "--device", "host"}), missing);
  check_refused(run(dir, {"trace", mesh, "--rays", dir.path(), "--hits", hits, "--device", "host"}),
                dir.path(), {"directory"});
  CHECK_MESSAGE(dir.list() == std::vector<std::string>{"odd.bin"}, "a hits file was left in " << dir.path());
}

TEST_CASE("cli: --help on each subcommand exits 0") {
  TempDir dir("clrt_test_cli");
  Result top = run(dir, {"--help"});
  CHECK_MESSAGE(top.status == 0, "clrt --help: exit status " << top.status << ", stderr: " << top.err);
  // The subcommands are the first words of the lines after "Subcommands:".
  std::vector<std::string> commands;
  std::istringstream lines(top.out);
  bool listing = false;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("Subcommands:", 0) == 0)
      listing = true;
    else if (listing && line.rfind("  ", 0) == 0)
      commands.push_back(line.substr(2, line.find(' ', 2) - 2));
    else if (listing)
      break;
  }
  for (const char* required : {"info", "render", "trace"})
    CHECK_MESSAGE(std::find(commands.begin(), commands.end(), required) != commands.end(),
                  "clrt --help does not list " << std::string(required) << ":\n"
                                               << top.out);
  for (const std::string& cmd : commands) {
    Result r = run(dir, {cmd, "--help"});
    CHECK_MESSAGE(r.status == 0,
                  "clrt " << cmd << " --help: exit status " << r.status << ", stderr: " << r.err);
    CHECK_MESSAGE(r.out.find(cmd) != std::string::npos, "clrt " << cmd << " --help does not mention " << cmd);
  }
}

namespace {

/// The line of `text` that starts with `prefix`, without the prefix ("" when none).
std::string line_after(const std::string& text, const std::string& prefix) {
  std::istringstream lines(text);
  for (std::string line; std::getline(lines, line);)
    if (line.rfind(prefix, 0) == 0) return line.substr(prefix.size());
  return "";
}

}  // namespace

TEST_CASE("cli: --device auto traces on the runner clrt devices ranks first, and says why" * doctest::test_suite("opencl")) {
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::string rays = dir.write("rays.bin", two_rays());
  Result devices = run(dir, {"devices"});
  REQUIRE_MESSAGE(devices.status == 0, "clrt devices: exit status " << devices.status << ", stderr: " << devices.err);
  std::string choice = line_after(devices.out, "--device auto: ");
  REQUIRE_MESSAGE(!choice.empty(), "clrt devices does not say what --device auto picks:\n" << devices.out);
  std::string runner = choice.substr(0, choice.find(' '));
  Result r = run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/h.bin", "--device", "auto"});
  CHECK_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
  std::string device = line_after(r.out, "device: ");
  CHECK_MESSAGE(device.rfind(runner == "host" ? "host float" : runner, 0) == 0,
                "clrt devices says auto picks " << runner << ", trace used: " << device);
  CHECK_MESSAGE(device.find("(auto: ") != std::string::npos, "no reason given: " << device);
  // Every spec that names something here prints its device and a reason.
  bool cl = line_after(devices.out, "--device cl: ").rfind("cl:", 0) == 0;
  bool cl00 = devices.out.find("  cl:0:0  ") != std::string::npos;
  for (std::string d : {"host", "cl", "cl:0:0", "auto"})
    if ((d != "cl" || cl) && (d != "cl:0:0" || cl00)) {
      Result k = run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/h.bin", "--device", d});
      CHECK_MESSAGE(k.status == 0, k.command << ": exit status " << k.status << ", stderr: " << k.err);
      CHECK_MESSAGE(line_after(k.out, "device: ").find(" (") != std::string::npos, k.command << ": " << k.out);
    }
}

TEST_CASE("cli: trace --reps reports the first pass apart and the median of the others, with the same hits") {
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::string rays = dir.write("rays.bin", two_rays());
  Result one = run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/one.bin", "--device", "host"});
  REQUIRE_MESSAGE(one.status == 0, one.command << ": exit status " << one.status << ", stderr: " << one.err);
  Result reps =
      run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/reps.bin", "--device", "host", "--reps", "3"});
  REQUIRE_MESSAGE(reps.status == 0, reps.command << ": exit status " << reps.status << ", stderr: " << reps.err);
  CHECK_MESSAGE(reps.out.find("2 rays, first pass: trace ") != std::string::npos, reps.out);
  CHECK_MESSAGE(reps.out.find("3 timed passes after it: trace median ") != std::string::npos, reps.out);
  CHECK_MESSAGE(reps.out.find("every pass gave the same answers") != std::string::npos, reps.out);
  CHECK_MESSAGE(slurp(dir.path() + "/reps.bin") == slurp(dir.path() + "/one.bin"), "--reps 3 wrote other hits");
  // Two rays trace at a small fraction of a Mray/s: the rate keeps three significant digits.
  for (const Result* r : {&one, &reps}) {
    std::string out = r->out;
    size_t end = out.find(" Mrays/s");
    REQUIRE_MESSAGE(end != std::string::npos, r->out);
    std::string rate = out.substr(out.rfind(' ', end - 1) + 1, end - out.rfind(' ', end - 1) - 1);
    size_t first = rate.find_first_not_of("0.");
    size_t digits = 0;
    for (size_t i = first; i < rate.size(); ++i) digits += rate[i] != '.';
    CHECK_MESSAGE((first != std::string::npos && (digits == 3 || (rate.find('.') == std::string::npos && digits > 3))),
                  "rate '" << rate << "' in: " << r->out);
  }
  check_usage_error(
      run(dir, {"trace", mesh, "--rays", rays, "--hits", dir.path() + "/x.bin", "--reps", "-1"}), {"--reps"});
}

TEST_CASE("cli: rays --kind diffuse and shadow leave the camera rays' hits, one diffuse ray per hit") {
  TempDir dir("clrt_test_cli");
  const std::string mesh = cached_mesh("bunny.obj");
  const std::string cam = dir.path() + "/camera.bin", hits = dir.path() + "/hits.bin";
  auto ok = [](const Result& r) {
    REQUIRE_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
  };
  ok(run(dir, {"rays", mesh, "-o", cam, "--width", "40", "--height", "30"}));
  ok(run(dir, {"trace", mesh, "--rays", cam, "--hits", hits, "--device", "host"}));
  std::string c = slurp(cam), h = slurp(hits);
  REQUIRE(c.size() == 40 * 30 * sizeof(RtRay));
  REQUIRE(h.size() == 40 * 30 * 20);
  // The hit points of the camera rays (20-byte hit records: t first), in ray order.
  std::vector<std::array<double, 3>> points;
  for (size_t i = 0; i < 40 * 30; ++i) {
    RtRay r;
    float t;
    std::memcpy(&r, c.data() + i * sizeof(RtRay), sizeof r);
    std::memcpy(&t, h.data() + i * 20, 4);
    if (std::isfinite(t)) points.push_back({r.o_x + double(t) * r.d_x, r.o_y + double(t) * r.d_y, r.o_z + double(t) * r.d_z});
  }
  REQUIRE(points.size() > 50);
  for (std::string kind : {"diffuse", "shadow"}) {
    const std::string out = dir.path() + "/" + kind + ".bin";
    Result r = run(dir, {"rays", mesh, "-o", out, "--width", "40", "--height", "30", "--kind", kind});
    ok(r);
    std::string s = slurp(out);
    REQUIRE(s.size() % sizeof(RtRay) == 0);
    const size_t n = s.size() / sizeof(RtRay);
    CHECK_MESSAGE(r.out.find("wrote " + std::to_string(n) + " " + kind + " rays") != std::string::npos, r.out);
    if (kind == "diffuse") CHECK(n == points.size());
    CHECK(n > 0);
    CHECK(n <= points.size());  // the bunny has one light: at most one shadow ray per hit
    // Each ray leaves one of the hit points (offset by a hair along the normal): in order.
    size_t k = 0, far = 0;
    for (size_t i = 0; i < n; ++i) {
      RtRay ray;
      std::memcpy(&ray, s.data() + i * sizeof(RtRay), sizeof ray);
      auto dist = [&](size_t p) {
        return std::hypot(ray.o_x - points[p][0], ray.o_y - points[p][1], ray.o_z - points[p][2]);
      };
      while (k < points.size() && dist(k) > 1e-4) ++k;
      far += k == points.size();
      if (k < points.size()) ++k;
    }
    CHECK_MESSAGE(far == 0, far << " of " << n << " " << kind << " rays leave no camera hit point");
  }
  // A built scene gives the same camera rays as its source.
  const std::string built = dir.path() + "/bunny.clrt", from_built = dir.path() + "/camera_built.bin";
  ok(run(dir, {"build", mesh, "-o", built}));
  ok(run(dir, {"rays", built, "-o", from_built, "--width", "40", "--height", "30"}));
  CHECK_MESSAGE(slurp(from_built) == c, "clrt rays on the .clrt wrote other camera rays than on the .obj");
  check_usage_error(run(dir, {"rays", mesh, "-o", dir.path() + "/x.bin", "--kind", "sideways"}), {"--kind"});
}

TEST_CASE("cli: usage errors exit 2 with one line on stderr, --help exits 0, other errors stay 1" * doctest::test_suite("opencl")) {
  TempDir dir("clrt_test_cli");
  std::string mesh = kCorpus + "ok_relative_indices.obj";
  std::string png = dir.path() + "/out.png", rays = dir.path() + "/rays.bin", hits = dir.path() + "/hits.bin";
  Result width0 = run(dir, {"render", mesh, "-o", png, "--width", "0"});
  check_usage_error(width0, {"--width", "0"});
  CHECK_MESSAGE(width0.err.rfind("clrt render: ", 0) == 0,
                "the line does not name the subcommand: " << width0.err);
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--height", "tall"}), {"--height"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--jpeg-quality", "101"}), {"--jpeg-quality"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--no-such-option"}), {"--no-such-option"});
  check_usage_error(run(dir, {"render", mesh}), {"--output"});
  check_usage_error(run(dir, {"render", "-o", png}), {"scene"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "extra.obj"}), {"extra.obj"});
  check_usage_error(run(dir, {}), {"subcommand"});
  check_usage_error(run(dir, {"frobnicate"}), {"frobnicate"});
  check_usage_error(run(dir, {"stitch", "-o", png}), {"tiles"});
  check_usage_error(run(dir, {"stitch", "-o", png, "--jpeg-quality", "0", "a.png"}), {"--jpeg-quality"});
  check_usage_error(run(dir, {"trace", mesh, "--rays", rays, "--hits", hits, "--reps", "-1"}), {"--reps"});
  CHECK_MESSAGE(dir.list().empty(), "a usage error left files in " << dir.path());
  for (const std::vector<std::string>& args :
       std::vector<std::vector<std::string>>{{"--help"}, {"-h"}, {"render", "--help"}, {"stitch", "-h"}}) {
    Result r = run(dir, args);
    INFO("command: " << r.command);
    CHECK_MESSAGE(r.status == 0, "exit status " << r.status << ", stderr: " << r.err);
    CHECK_MESSAGE(r.out.find("Usage:") != std::string::npos, "no help on stdout: " << r.out);
    CHECK_MESSAGE(r.err.empty(), "stderr is not empty: " << r.err);
  }
  // CLI11 runs a subcommand's work inside its parse: an error there is still a refused input.
  check_refused(run(dir, {"render", dir.path() + "/missing.obj", "-o", png}), dir.path() + "/missing.obj");
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--frames", "0"}), {"--frames 0"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--device", "gpu9"}), {"--device"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--device", "cl:0"}), {"--device"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--quality", "best"}), {"--quality"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--layout", "quad"}), {"--layout"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--tlas", "bvh"}), {"--tlas"});
  check_usage_error(run(dir, {"render", mesh, "-o", png, "--tile", "0,0,9999,1"}), {"--tile"});
  // A well-formed device that does not exist is not a usage error.
  check_refused(run(dir, {"render", mesh, "-o", png, "--device", "cl:97:0"}), "cl:97:0");
  CHECK_MESSAGE(dir.list().empty(), "a refused render left files in " << dir.path());
}

namespace {

const int kImageWidth = 48, kImageHeight = 32;

/// A sphere on a ground plane under a point light bright enough that the linear image passes
/// 1 (what a .hdr keeps and an 8-bit format clamps). Returns the scene file.
std::string write_bright_scene(const TempDir& dir) {
  clrt::save_obj(uv_sphere({0, 0, 0}, 0.8, 24, 12), dir.path() + "/ball.obj");
  clrt::save_obj(height_grid(4, [](double, double) { return 0.0; }), dir.path() + "/ground.obj");
  return dir.write(
      "scene.json",
      R"({"meshes": [{"name": "ball", "file": "ball.obj"}, {"name": "ground", "file": "ground.obj"}],
    "instances": [{"mesh": "ball", "translate": [0, 0.8, 0]}, {"mesh": "ground", "translate": [-3, 0, -3], "scale": 6}],
    "camera": {"eye": [0, 2, 5], "target": [0, 0.6, 0], "fov_y": 45},
    "lights": [{"type": "point", "position": [2, 4, 3], "intensity": [120, 120, 120]}]})");
}

/// clrt render arguments of a scene at the image tests' size, on the host.
std::vector<std::string> image_render_args(const std::string& scene, const std::string& out) {
  const std::string w = std::to_string(kImageWidth), h = std::to_string(kImageHeight);
  return {"render", scene, "-o", out, "--width", w, "--height", h, "--device", "host"};
}

/// An image file decoded by stb_image as 8-bit RGB (empty when it cannot decode it).
struct Decoded {
  int width = 0, height = 0;
  std::vector<uint8_t> rgb;
};

Decoded decode8(const std::string& path) {
  Decoded d;
  int n = 0;
  unsigned char* px = stbi_load(path.c_str(), &d.width, &d.height, &n, 3);
  if (px) d.rgb.assign(px, px + size_t(d.width) * size_t(d.height) * 3);
  stbi_image_free(px);
  return d;
}

/// PSNR in dB of two 8-bit images of one size.
double psnr8(const std::vector<uint8_t>& a, const std::vector<uint8_t>& b) {
  double se = 0;
  for (size_t i = 0; i < a.size(); ++i) se += (double(a[i]) - b[i]) * (double(a[i]) - b[i]);
  return se == 0 ? INFINITY : 10 * std::log10(255.0 * 255.0 * double(a.size()) / se);
}

/// Checks a decoded image has the size of `want` and the same bytes, naming the first pixel that differs.
void check_same_pixels(const Decoded& got, const Decoded& want, const std::string& what) {
  INFO(what);
  REQUIRE_MESSAGE(!got.rgb.empty(), "stb_image cannot decode it: " << stbi_failure_reason());
  REQUIRE(got.width == want.width);
  REQUIRE(got.height == want.height);
  size_t differ = 0, first = 0;
  for (size_t i = 0; i < got.rgb.size(); ++i)
    if (got.rgb[i] != want.rgb[i] && differ++ == 0) first = i / 3;
  CHECK_MESSAGE(differ == 0, differ << " bytes differ, the first at pixel (" << first % size_t(want.width)
                                    << ", " << first / size_t(want.width) << ")");
}

}  // namespace

TEST_CASE("cli: render writes PNG, JPEG, BMP, TGA or Radiance HDR by the output's extension") {
  TempDir dir("clrt_test_cli");
  const std::string scene = write_bright_scene(dir);
  auto render_to = [&](const std::string& name, const std::vector<std::string>& more = {}) {
    std::string out = dir.path() + "/" + name;
    std::vector<std::string> args = image_render_args(scene, out);
    args.insert(args.end(), more.begin(), more.end());
    Result r = run(dir, args);
    INFO("command: " << r.command);
    REQUIRE_MESSAGE(r.status == 0, "exit status " << r.status << ", stderr: " << r.err);
    CHECK_MESSAGE(r.out.find("wrote " + out) != std::string::npos, r.out);
    return out;
  };
  const std::string png = render_to("out.png");
  CHECK(slurp(png).rfind("\x89PNG\r\n\x1a\n", 0) == 0);
  const Decoded want = decode8(png);
  REQUIRE(want.width == kImageWidth);
  REQUIRE(want.height == kImageHeight);

  SUBCASE("lossless: BMP and TGA hold the PNG's pixels") {
    for (const std::string name : {"out.bmp", "out.BMP", "out.tga", "out.Tga"}) {
      const std::string path = render_to(name);
      const std::string bytes = slurp(path);
      std::string lower = name;
      for (char& c : lower) c = char(std::tolower(static_cast<unsigned char>(c)));
      if (clrt::ends_with(lower, ".bmp"))
        CHECK_MESSAGE(bytes.rfind("BM", 0) == 0, name << " does not start with BM");
      int w = 0, h = 0, n = 0;
      REQUIRE_MESSAGE(stbi_info(path.c_str(), &w, &h, &n),
                      name << ": stb_image does not read it: " << stbi_failure_reason());
      CHECK(w == kImageWidth);
      CHECK(h == kImageHeight);
      check_same_pixels(decode8(path), want, name);
    }
  }
  SUBCASE("JPEG: close to the PNG, --jpeg-quality reaches the encoder") {
    std::map<int, double> quality_psnr;
    std::map<int, size_t> quality_bytes;
    for (const auto& entry :
         {std::pair<std::string, int>{"out.jpg", 90}, {"q95.JPEG", 95}, {"q20.jpeg", 20}}) {
      // Named copies, not a structured binding: clang 14 cannot capture those in doctest's lambdas.
      const std::string name = entry.first;
      const int quality = entry.second;
      const std::string path =
          quality == 90 ? render_to(name) : render_to(name, {"--jpeg-quality", std::to_string(quality)});
      const std::string bytes = slurp(path);
      CHECK_MESSAGE(bytes.rfind("\xFF\xD8\xFF", 0) == 0, name << " does not start with the JPEG SOI marker");
      Decoded got = decode8(path);
      REQUIRE_MESSAGE(got.width == kImageWidth, name << ": " << stbi_failure_reason());
      REQUIRE(got.height == kImageHeight);
      quality_psnr[quality] = psnr8(got.rgb, want.rgb);
      quality_bytes[quality] = bytes.size();
      MESSAGE(name << ": quality " << quality << ", " << bytes.size() << " bytes, PSNR "
                   << quality_psnr[quality] << " dB against the PNG");
    }
    CHECK(quality_psnr[90] > 30);  // the default
    CHECK(quality_psnr[95] > quality_psnr[20]);
    CHECK(quality_bytes[95] > quality_bytes[20]);
  }
  SUBCASE("HDR: the linear, unclamped image of the same render") {
    const std::string path = render_to("out.hdr");
    CHECK(slurp(path).rfind("#?RADIANCE\n", 0) == 0);
    // The same render in this process: the CLI's defaults with --device host (wide layout).
    clrt::World world(clrt::load_scene(scene));
    clrt::HostTracer host(clrt::Precision::single, 0, clrt::Layout::wide);
    clrt::RenderOptions options;
    options.width = kImageWidth, options.height = kImageHeight;
    clrt::RenderStats stats;
    const clrt::Image linear = clrt::render(world, host, options, stats);
    // It is the render the CLI made: its sRGB encoding is the PNG.
    check_same_pixels(Decoded{linear.width, linear.height, clrt::to_srgb8(linear).rgb}, want,
                      "in-process render");
    int w = 0, h = 0, n = 0;
    REQUIRE(stbi_is_hdr(path.c_str()));
    float* px = stbi_loadf(path.c_str(), &w, &h, &n, 3);
    REQUIRE_MESSAGE(px != nullptr, stbi_failure_reason());
    std::vector<float> got(px, px + size_t(w) * size_t(h) * 3);
    stbi_image_free(px);
    REQUIRE(w == kImageWidth);
    REQUIRE(h == kImageHeight);
    // RGBE keeps 8 bits of the largest channel's mantissa (truncated): each channel is within
    // 1/128 of the pixel's largest value.
    size_t worse = 0, first = 0;
    float brightest = 0, brightest_got = 0;
    for (size_t p = 0; p < got.size() / 3; ++p) {
      const float* l = &linear.rgb[3 * p];
      const float largest = std::max({l[0], l[1], l[2]});
      brightest = std::max(brightest, largest);
      for (int c = 0; c < 3; ++c) {
        brightest_got = std::max(brightest_got, got[3 * p + c]);
        if (!(std::abs(got[3 * p + c] - l[c]) <= largest / 128 + 1e-30f) && worse++ == 0) first = p;
      }
    }
    CHECK_MESSAGE(worse == 0, worse << " channel values are off, the first at pixel (" << first % size_t(w)
                                    << ", " << first / size_t(w) << "): " << got[3 * first] << " "
                                    << got[3 * first + 1] << " " << got[3 * first + 2] << " against "
                                    << linear.rgb[3 * first] << " " << linear.rgb[3 * first + 1] << " "
                                    << linear.rgb[3 * first + 2]);
    REQUIRE_MESSAGE(brightest > 1.5f, "the scene is too dark to show the .hdr is unclamped: " << brightest);
    CHECK_MESSAGE(brightest_got > 1.5f, "the .hdr is clamped: its brightest value is " << brightest_got);
  }
}

TEST_CASE("cli: stitch writes the whole image in the format of its extension") {
  TempDir dir("clrt_test_cli");
  const std::string scene = write_bright_scene(dir);
  auto render = [&](const std::string& out, const std::vector<std::string>& more = {}) {
    std::vector<std::string> args = image_render_args(scene, out);
    args.insert(args.end(), more.begin(), more.end());
    Result r = run(dir, args);
    REQUIRE_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
  };
  const std::string whole = dir.path() + "/whole.png", left = dir.path() + "/left.png",
                    right = dir.path() + "/right.png";
  render(whole);
  render(left, {"--tile", "0,0,20," + std::to_string(kImageHeight)});
  render(right, {"--tile", "20,0," + std::to_string(kImageWidth - 20) + "," + std::to_string(kImageHeight)});
  const Decoded want = decode8(whole);
  for (const std::string name : {"s.png", "s.bmp", "s.TGA"}) {
    const std::string out = dir.path() + "/" + name;
    Result r = run(dir, {"stitch", "-o", out, left, right});
    REQUIRE_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
    check_same_pixels(decode8(out), want, name);
  }
  const std::string jpg = dir.path() + "/s.jpg";
  Result r = run(dir, {"stitch", "-o", jpg, "--jpeg-quality", "95", left, right});
  REQUIRE_MESSAGE(r.status == 0, r.command << ": exit status " << r.status << ", stderr: " << r.err);
  CHECK(slurp(jpg).rfind("\xFF\xD8\xFF", 0) == 0);
  const Decoded got = decode8(jpg);
  REQUIRE(got.width == kImageWidth);
  REQUIRE(got.height == kImageHeight);
  CHECK(psnr8(got.rgb, want.rgb) > 30);
}

TEST_CASE("cli: an unknown or missing image extension is refused in one line before the scene is loaded") {
  TempDir dir("clrt_test_cli");
  TempDir out_dir("clrt_test_cli_out");
  // The scene does not exist: a refusal naming the output shows the output was checked first.
  const std::string scene = dir.path() + "/no_such_scene.json";
  auto render_to = [&](const std::string& out, const std::vector<std::string>& more = {}) {
    std::vector<std::string> args = {"render", scene,      "-o", out,        "--width",
                                     "8",      "--height", "8",  "--device", "host"};
    args.insert(args.end(), more.begin(), more.end());
    return run(dir, args);
  };
  for (const std::string name : {"out.xyz", "out.png.txt", "out", "out.", "frame_%03d", "dir.png/out"}) {
    const std::string out = out_dir.path() + "/" + name;
    if (name == "dir.png/out") std::filesystem::create_directories(out_dir.path() + "/dir.png");
    for (const std::vector<std::string>& more : {std::vector<std::string>{}, {"--frames", "2"}}) {
      if (name != "frame_%03d" && !more.empty()) continue;
      Result r = render_to(out, more);
      check_refused(r, out, {"image extension", "use .png, .jpg, .jpeg, .bmp, .tga or .hdr"});
      CHECK_MESSAGE(r.err.find("no_such_scene") == std::string::npos, "the scene was read first: " << r.err);
    }
  }
  // Tiles are PNG: clrt stitch reads them back losslessly.
  for (const std::string name : {"tile.jpg", "tile.hdr", "tile.bmp"}) {
    const std::string out = out_dir.path() + "/" + name;
    Result r = render_to(out, {"--tile", "0,0,4,4"});
    check_refused(r, out, {"--tile", "PNG"});
    CHECK_MESSAGE(r.err.find("no_such_scene") == std::string::npos, "the scene was read first: " << r.err);
  }
  // clrt stitch checks its output before reading the tiles (which do not exist either).
  const std::string tile = dir.path() + "/no_such_tile.png";
  check_refused(run(dir, {"stitch", "-o", out_dir.path() + "/s.xyz", tile}), out_dir.path() + "/s.xyz",
                {"unknown image extension"});
  Result hdr = run(dir, {"stitch", "-o", out_dir.path() + "/s.hdr", tile});
  check_refused(hdr, out_dir.path() + "/s.hdr", {"8-bit", ".hdr"});
  CHECK_MESSAGE(hdr.err.find("no_such_tile") == std::string::npos, "the tiles were read first: " << hdr.err);
  CHECK_MESSAGE(out_dir.list() == std::vector<std::string>{"dir.png"},
                "files were left in " << out_dir.path());
  CHECK_MESSAGE(out_dir.list("/dir.png").empty(), "files were left in " << out_dir.path() << "/dir.png");
}
