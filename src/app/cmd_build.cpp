#include <cstdio>

#include "app.h"

namespace clrt {

void add_build(CLI::App& app) {
  auto* cmd = app.add_subcommand("build", "build a scene's BVHs once and write them to a .clrt file");
  auto args = std::make_shared<SceneArgs>();
  args->default_quality = BuildQuality::high;
  args->default_reason = "the default for build: a .clrt file is built once and traced many times";
  auto out = std::make_shared<std::string>();
  args->add(cmd);
  cmd->add_option("-o,--output", *out, "output .clrt file")->required();
  cmd->callback([=] {
    check_writable(*out);  // before the work; write_file_atomic checks again
    Scene scene = args->load();
    Timer t;
    scene.save(*out);
    std::printf("wrote %s (BLAS build %.1f ms, write %.1f ms)\n", out->c_str(), scene.info().blas_build_ms, t.ms());
  });
}

}  // namespace clrt
