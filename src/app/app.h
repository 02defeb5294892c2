#pragma once
/// Shared pieces of the clrt subcommands.
#include <CLI/CLI.hpp>
#include <clrt/clrt.h>
#include <clrt/files.h>

#include <chrono>
#include <memory>
#include <string>
#include <vector>

namespace clrt {

/// A command-line value that clrt checks itself (--frames, --tile) is wrong: a usage error,
/// exit status 2 like the option parser's own (which checks --device, --quality, --layout and
/// --tlas through validators, before any work).
struct UsageError : Error {
  using Error::Error;
};

/// Options every command that loads a scene shares.
struct SceneArgs {
  std::string scene;
  std::string tlas = "sah";
  std::string quality;  ///< --quality; empty: the scene file's per mesh, else default_quality
  BuildQuality default_quality = BuildQuality::medium;
  /// Why default_quality is this command's default (printed with the choice).
  std::string default_reason = "the default: the binned SAH builds fast, and the high build pays for itself only "
                               "after hundreds of millions of rays (docs/build-quality.md)";
  bool verbose = false;
  int camera = -1;  ///< --camera N: a glTF file's N-th perspective camera (-1: the first)
  void add(CLI::App* cmd);
  /// The options of Scene::load these arguments ask for.
  SceneOptions options() const;
  /// Loads and builds the scene (scene JSON, .obj, glTF or .clrt) through the library,
  /// printing the build quality and why.
  Scene load() const;
  void announce_quality(const Scene& scene) const;
};

/// --device host|cl|cl:P:D|auto, --threads, --layout binary|wide|auto.
struct DeviceArgs {
  std::string device = "auto";
  std::string layout = "auto";
  std::string packets = "auto";
  int threads = 0;
  void add(CLI::App* cmd);
  /// The device chosen: host, an OpenCL device, or for auto the one the library ranks first
  /// (a discrete GPU, else a large integrated GPU, else host); prints which one (and why)
  /// when `announce`. The layout is the one asked for, or for auto the one measured faster
  /// (see default_layout); printed with the reason.
  Device make(bool announce = true) const;
  /// The layout make() uses (auto resolved).
  Layout resolved_layout() const;
};

/// Wall-clock stopwatch in milliseconds, for the figures the commands print.
class Timer {
 public:
  void reset() { start_ = std::chrono::steady_clock::now(); }
  double ms() const { return std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - start_).count(); }

 private:
  std::chrono::steady_clock::time_point start_ = std::chrono::steady_clock::now();
};

/// Whether s ends with suffix.
inline bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

/// `names` and one more choice (the layout options' "auto" or "all"), for CLI::IsMember.
std::vector<std::string> with_choice(std::vector<std::string> names, const char* extra);

/// Prints "note: " + note once per distinct note and process (nothing for an empty note): the
/// kernels are timed by the host clock, so the rates that follow are of that clock.
void print_clock_note(const std::string& note);

void add_info(CLI::App& app);
void add_render(CLI::App& app);
void add_trace(CLI::App& app);
void add_devices(CLI::App& app);
void add_rays(CLI::App& app);
void add_build(CLI::App& app);
void add_bench(CLI::App& app);
void add_stitch(CLI::App& app);
void add_view(CLI::App& app);

}  // namespace clrt
