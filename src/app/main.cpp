/// clrt: the command line. Each subcommand lives in its own cmd_*.cpp; errors of any kind end
/// here as one line on stderr and exit status 1.
#include <CLI/CLI.hpp>

#include <cstdio>
#include <exception>

#include "app.h"
#include "core/error.h"

int main(int argc, char** argv) {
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
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  } catch (const std::bad_alloc&) {
    std::fprintf(stderr, "clrt: out of memory\n");
    return 1;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "clrt: %s\n", e.what());
    return 1;
  }
  return 0;
}
