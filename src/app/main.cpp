/// clrt: the command line. Each subcommand lives in its own cmd_*.cpp. Every error ends here as
/// one line on stderr: a usage error (CLI11 refusing the command line: a bad option value, an
/// unknown option, a missing option or subcommand, an extra argument) exits with status 2, any
/// other error with status 1. So does a value clrt checks itself (clrt::UsageError: --frames,
/// --tile). --help prints the help on stdout and exits 0.
#include <CLI/CLI.hpp>
#include <malloc.h>

#include <cstdio>
#include <exception>
#include <string>
#include <vector>

#include "app.h"

namespace {

/// "clrt[ subcommand]: CLI11's message", on one line.
std::string usage_message(const CLI::App& app, const CLI::ParseError& e) {
  std::string where = "clrt";
  for (const CLI::App* sub = &app; !sub->get_subcommands().empty();) {
    sub = sub->get_subcommands().front();
    where += " " + sub->get_name();
  }
  std::string what = e.what();
  // CLI11 says only "A subcommand is required" for `clrt frobnicate`: name the word it left.
  const std::vector<std::string> left = app.remaining();
  if (app.get_subcommands().empty() && !left.empty())
    what = (left[0].rfind('-', 0) == 0 ? "unknown option '" : "unknown subcommand '") + left[0] +
           "' (see clrt --help)";
  for (char& c : what)
    if (c == '\n' || c == '\r') c = ' ';
  while (!what.empty() && what.back() == ' ') what.pop_back();
  return where + ": " + what;
}

}  // namespace

int main(int argc, char** argv) {
  // Blocks under 32 MB come from malloc's heap and freed ones stay there (glibc's default
  // maps each block of 128 KB or more afresh until frees raise that bound): a frame's TLAS
  // rebuild then reuses the last frame's pages instead of faulting in new ones, which this
  // virtual machine pays about 5 us a 4 KB page for. Larger arrays (the BVHs) have their own
  // 2 MB pages (core/big_array.h).
  mallopt(M_MMAP_THRESHOLD, 32 << 20);
  mallopt(M_TRIM_THRESHOLD, 256 << 20);
  CLI::App app{"clrt: an OpenCL ray tracer over instanced two-level BVHs"};
  app.require_subcommand(1);
  clrt::add_info(app);
  clrt::add_render(app);
  clrt::add_trace(app);
  clrt::add_devices(app);
  clrt::add_rays(app);
  clrt::add_build(app);
  clrt::add_bench(app);
  clrt::add_stitch(app);
  clrt::add_view(app);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    // --help (CLI::CallForHelp) and its kin are ParseErrors with exit code 0: CLI11 prints them.
    if (e.get_exit_code() == static_cast<int>(CLI::ExitCodes::Success)) return app.exit(e);
    std::fprintf(stderr, "%s\n", usage_message(app, e).c_str());
    return 2;
  } catch (const clrt::UsageError& e) {
    std::fprintf(stderr, "clrt: %s\n", e.what());
    return 2;
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "clrt: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clrt: %s\n", e.what());
    return 1;
  }
  return 0;
}
