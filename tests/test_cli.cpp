// The clrt command line on bad input: every bad scene, mesh, ray file or output path ends in
// exit status 1 and exactly one line on stderr naming the file, and leaves no output behind.
#include <doctest/doctest.h>

#include <random>
#include <string>
#include <tuple>
#include <vector>

#include "cli_util.h"
#include "core/file_util.h"

using namespace std::string_literals;
using namespace clrt::test;

namespace {

const std::string kCorpus = std::string(CLRT_SOURCE_DIR) + "/tests/corpus/";

/// Two valid rays (32-byte records: origin, tmin, direction, tmax) towards the z = 0 plane.
std::string two_rays() {
  const float rays[16] = {0.25f, 0.25f, 1, 0, 0, 0, -1, 1e30f, 5, 5, 1, 0, 0, 0, -1, 1e30f};
  return std::string(reinterpret_cast<const char*>(rays), sizeof rays);
}

/// Runs info, render and trace on `input` and checks each refuses it and writes nothing: after
/// the run the output directory holds only what it held before (the rays file).
void check_all_commands_refuse(const std::string& input, const std::string& names,
                               const std::vector<std::string>& also = {}) {
  TempDir dir("clrt_test_cli");
  std::string rays = dir.write("rays.bin", two_rays());
  std::string png = dir.path() + "/out.png", hits = dir.path() + "/hits.bin";
  check_refused(run(dir, {"info", input}), names, also);
  check_refused(run(dir, {"render", input, "-o", png, "--width", "8", "--height", "8", "--device", "host"}),
                names, also);
  check_refused(run(dir, {"trace", input, "--rays", rays, "--hits", hits, "--device", "host"}), names, also);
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
  for (const char* file : {"ok_relative_indices.obj", "ok_missing_mtl.obj"}) {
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
