#pragma once
/// clrt view: a scene in a window, rendered progressively on any runner (the host tracer or an
/// OpenCL device), with fly-through controls, animation, screenshots and a script of input
/// events for tests and demos. The window is GLFW and OpenGL (src/app/view/window.cpp, built
/// when CMake finds them); rendering runs on a worker thread through the public API, so the
/// window answers its events while a slow frame renders.
#include <clrt/clrt.h>

#include <string>

namespace clrt {

/// What clrt view was asked for.
struct ViewOptions {
  std::string scene;
  SceneOptions scene_options;
  std::string device = "auto";  ///< the first runner (host, auto, cl, cl:P:D)
  DeviceOptions device_options;
  int width = 960, height = 540;
  int spp_max = 256;
  std::string script;      ///< --script FILE: timed input events
  int exit_after = 0;      ///< --exit-after N: quit after N frames (0: run until closed)
  std::string screenshot;  ///< --screenshot PATH: written at --exit-after, and by P
  bool stats = false;      ///< --stats: print the frame and window timings at exit
};

/// The controls, as `clrt view --help` and the H key print them.
const char* view_controls();
/// The --script format, for --help.
const char* view_script_help();

/// Whether this clrt was built with the window (GLFW and OpenGL).
bool view_available();

/// Opens the window and runs until it is closed, Esc, or --exit-after (exit status 0). Errors
/// (no display, a scene that does not load, a bad script) throw clrt::Error.
void run_view(const ViewOptions& options);

}  // namespace clrt
