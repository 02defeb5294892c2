// The kernel sources built into the library: the table against kernels/ on disk, and the
// host-side #include expansion against the preprocessor.
#include <doctest/doctest.h>

#include <cctype>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "cli_util.h"
#include "core/error.h"
#include "trace/kernel_source.h"

using namespace clrt;

namespace {

const std::string kernel_folder = std::string(CLRT_SOURCE_DIR) + "/kernels";

/// A lookup over a few named texts, as expand_kernel_includes takes it.
KernelLookup files(const std::map<std::string, std::string>& texts) {
  return [texts](const std::string& name) -> std::optional<std::string> {
    auto it = texts.find(name);
    return it == texts.end() ? std::nullopt : std::optional<std::string>(it->second);
  };
}

/// The lines of `clang -E` output that hold tokens, each as "file:line: text", with the file
/// (its name alone) and the line its markers give: where the compiler's messages point.
std::vector<std::string> located_lines(const std::string& text) {
  std::vector<std::string> lines;
  std::string file;
  long number = 0;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) {
    if (line.size() > 2 && line.compare(0, 2, "# ") == 0 && std::isdigit(static_cast<unsigned char>(line[2]))) {
      number = std::stol(line.substr(2));  // # 12 "/path/rt_types.h" 2
      size_t open = line.find('"'), close = line.rfind('"');
      file = std::filesystem::path(line.substr(open + 1, close - open - 1)).filename();
      continue;
    }
    size_t first = line.find_first_not_of(" \t\r"), last = line.find_last_not_of(" \t\r");
    if (first != std::string::npos)
      lines.push_back(file + ":" + std::to_string(number) + ": " + line.substr(first, last - first + 1));
    ++number;
  }
  return lines;
}

}  // namespace

TEST_CASE("the built-in kernel files are the files of kernels/, byte for byte") {
  std::set<std::string> on_disk, built_in;
  for (const auto& e : std::filesystem::directory_iterator(kernel_folder)) {
    std::string ext = e.path().extension();
    if (ext == ".cl" || ext == ".h") on_disk.insert(e.path().filename());
  }
  size_t count = 0;
  const EmbeddedKernel* table = embedded_kernels(count);
  for (size_t i = 0; i < count; ++i) {
    built_in.insert(table[i].name);
    INFO("kernels/" << table[i].name);
    CHECK(table[i].data[table[i].size] == '\0');
    std::string disk = test::slurp(kernel_folder + "/" + table[i].name);
    CHECK_MESSAGE(table[i].text() == disk, "the built-in copy (" << table[i].size << " bytes) differs from the file ("
                                                                  << disk.size() << " bytes): rebuild");
    CHECK(find_embedded_kernel(table[i].name) == &table[i]);
  }
  CHECK(built_in == on_disk);
  CHECK(on_disk.count("trace.cl") == 1);
  CHECK(find_embedded_kernel("no_such.cl") == nullptr);
}

TEST_CASE("include expansion: each include replaced where it stands, with #line, as the preprocessor would") {
  auto lookup = files({{"main.cl", "#include \"guarded.h\"\n#include \"plain.h\"\nint a;\n  # include \"plain.h\" // again\n"},
                       {"guarded.h", "#ifndef G\n#define G\n#include \"plain.h\"\n#endif\n"},
                       {"plain.h", "int p;"}});
  CHECK(expand_kernel_includes("main.cl", lookup) ==
        "#line 1 \"main.cl\"\n"
        "#line 1 \"guarded.h\"\n#ifndef G\n#define G\n"
        "#line 1 \"plain.h\"\nint p;\n#line 3 \"guarded.h\"\n\n#endif\n#line 5 \"guarded.h\"\n"
        "#line 1 \"main.cl\"\n\n"
        "#line 1 \"plain.h\"\nint p;\n#line 2 \"main.cl\"\n\n"
        "int a;\n"
        "#line 1 \"plain.h\"\nint p;\n#line 4 \"main.cl\"\n // again\n");
}

TEST_CASE("include expansion: under #if it stays there, and comments, continuations, <> and unknown files are left") {
  auto lookup = files({{"main.cl",
                        "#ifdef X\n#include \"x.h\"\n#endif\n"
                        "/* a comment\n#include \"x.h\"\n*/\n"
                        "#define M \\\n#include \"x.h\"\n"
                        "const char* s = \"/*\"; #include \"x.h\"\n"
                        "#include <cstdint>\n#include \"missing.h\"\n#include\"x.h\"\n"},
                       {"x.h", "int x;\n"}});
  CHECK(expand_kernel_includes("main.cl", lookup) ==
        "#line 1 \"main.cl\"\n#ifdef X\n#line 1 \"x.h\"\nint x;\n#line 2 \"main.cl\"\n\n#endif\n#line 4 \"main.cl\"\n"
        "/* a comment\n#include \"x.h\"\n*/\n"
        "#define M \\\n#include \"x.h\"\n"
        "const char* s = \"/*\"; #include \"x.h\"\n"
        "#include <cstdint>\n#include \"missing.h\"\n"
        "#line 1 \"x.h\"\nint x;\n#line 12 \"main.cl\"\n\n");
}

TEST_CASE("include expansion: after a group holding an include, #elif, #else and #endif set the line again") {
  // Where the compiler skips a group, it skips the #line directives of the text expanded in it.
  auto lookup = files({{"main.cl", "#if A\n#ifdef B\n#include \"x.h\"\n#endif\n#else\n#include \"x.h\"\n#endif\nint end;\n"},
                       {"x.h", "int x;\n"}});
  CHECK(expand_kernel_includes("main.cl", lookup) ==
        "#line 1 \"main.cl\"\n#if A\n#ifdef B\n"
        "#line 1 \"x.h\"\nint x;\n#line 3 \"main.cl\"\n\n"
        "#endif\n#line 5 \"main.cl\"\n#else\n#line 6 \"main.cl\"\n"
        "#line 1 \"x.h\"\nint x;\n#line 6 \"main.cl\"\n\n"
        "#endif\n#line 8 \"main.cl\"\nint end;\n");
}

TEST_CASE("include expansion: #pragma once files expanded where they first appear, and cycles and unknown files are errors") {
  auto cycle = files({{"main.cl", "#include \"o.h\"\n#include \"o.h\"\n"},
                      {"o.h", "#pragma once\n#include \"main.cl\"\nint o;\n"}});
  // o.h's include of main.cl is a cycle: main.cl has no guard.
  CHECK_THROWS_WITH_AS(expand_kernel_includes("main.cl", cycle),
                       "o.h: #include \"main.cl\" is circular (main.cl -> o.h -> main.cl)", Error);
  auto once = files({{"main.cl", "#include \"o.h\"\n#include \"o.h\"\n"}, {"o.h", "#pragma once\nint o;\n"}});
  CHECK(expand_kernel_includes("main.cl", once) ==
        "#line 1 \"main.cl\"\n#line 1 \"o.h\"\n\nint o;\n#line 1 \"main.cl\"\n\n#line 2 \"main.cl\"\n\n");
  CHECK_THROWS_WITH_AS(expand_kernel_includes("none.cl", once), "none.cl: no such kernel file", Error);
  CHECK_THROWS_WITH_AS(built_in_kernel_source("none.cl"), "kernels/none.cl: no such kernel file built into clrt",
                       Error);
}

TEST_CASE("the built-in kernels, expanded, preprocess as the folder's with -I: same tokens, same file and line") {
#ifndef CLRT_CLANG
  MESSAGE("SKIPPED: no clang to preprocess OpenCL C with");
  std::exit(77);
#else
  test::TempDir dir("clrt_test_kernel_source");
  // The variants of the syntax tests (tests/CMakeLists.txt) and a few more.
  const std::vector<std::pair<std::string, std::string>> variants = {
      {"probe.cl", ""},
      {"trace.cl", ""},
      {"trace.cl", "-DRT_SINGLE -DRT_OCCLUSION"},
      {"trace.cl", "-DRT_PLAIN_SLAB -DRT_PLAIN_TRIANGLE -DRT_OCCLUSION"},
      {"trace.cl", "-DRT_WIDE -DRT_OCCLUSION"},
      {"trace.cl", "-DRT_WIDE -DRT_QUANT -DRT_SINGLE -DRT_PLAIN_SLAB"},
      {"render.cl", "-DRT_OCCLUSION"},
      {"render.cl", "-DRT_SINGLE -DRT_NORMALS -DRT_TEXTURES -DRT_MIRROR -DRT_OCCLUSION"},
      {"render.cl", "-DRT_WIDE -DRT_QUANT -DRT_NORMALS -DRT_TEXTURES -DRT_MIRROR -DRT_OCCLUSION"}};
  for (const auto& variant : variants) {
    // Named copies, not a structured binding: clang 14 cannot capture those in lambdas.
    const std::string file = variant.first, defines = variant.second;
    INFO(file << " " << defines);
    std::string expanded = dir.write("expanded.cl", built_in_kernel_source(file));
    auto preprocess = [&](const std::string& args, const std::string& out) {
      std::string cmd = std::string(CLRT_CLANG) + " -x cl -cl-std=CL1.2 -E " + defines + " " + args + " -o " +
                        test::quote(out);
      REQUIRE_MESSAGE(std::system(cmd.c_str()) == 0, cmd);
      return located_lines(test::slurp(out));
    };
    std::vector<std::string> from_folder = preprocess(
        "-I " + test::quote(kernel_folder) + " " + test::quote(kernel_folder + "/" + file), dir.path() + "/a.i");
    std::vector<std::string> built_in = preprocess(test::quote(expanded), dir.path() + "/b.i");
    CHECK(from_folder.size() > 100);
    size_t same = 0;
    while (same < std::min(from_folder.size(), built_in.size()) && from_folder[same] == built_in[same]) ++same;
    CHECK_MESSAGE(from_folder == built_in,
                  from_folder.size() << " and " << built_in.size() << " lines; the first that differ: the folder's "
                                     << (same < from_folder.size() ? from_folder[same] : "(end)")
                                     << ", the built-in's " << (same < built_in.size() ? built_in[same] : "(end)"));
  }
#endif
}
