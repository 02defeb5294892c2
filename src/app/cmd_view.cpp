// clrt view: the command line of the window (src/app/view.h); the window itself is
// src/app/view/window.cpp, built with GLFW and OpenGL.
#include <cstdio>

#include "app.h"
#include "view.h"

namespace clrt {

void add_view(CLI::App& app) {
  auto* cmd = app.add_subcommand("view", "show a scene in a window, rendered live and refined while the camera is still");
  cmd->footer(std::string("\n") + view_controls() + "\n" + view_script_help());
  auto args = std::make_shared<SceneArgs>();
  auto dev = std::make_shared<DeviceArgs>();
  auto o = std::make_shared<ViewOptions>();
  args->add(cmd);
  dev->add(cmd);
  cmd->add_option("--width", o->width, "image width")->capture_default_str()->check(CLI::Range(16, 8192));
  cmd->add_option("--height", o->height, "image height")->capture_default_str()->check(CLI::Range(16, 8192));
  cmd->add_option("--spp-max", o->spp_max, "samples per pixel at which a still view stops refining")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  cmd->add_option("--script", o->script, "replay the timed input events of FILE (see above)");
  cmd->add_option("--exit-after", o->exit_after, "render N frames, write --screenshot and exit 0")
      ->check(CLI::Range(1, 1000000));
  cmd->add_option("--screenshot", o->screenshot,
                  "PNG written at --exit-after and by P (with PATH.json: the camera, spp, device and time); "
                  "default for P: clrt_view_NNN.png");
  cmd->add_flag("--stats", o->stats, "print the frame times and the window's share of them at exit");
  cmd->callback([=] {
    if (!view_available())
      throw Error("view", "this clrt was built without GLFW and OpenGL (libglfw3-dev, libgl-dev); "
                          "clrt render writes images without a window");
    if (o->exit_after > 0 && o->screenshot.empty())
      throw UsageError("--exit-after", "needs --screenshot PATH, the image it writes");
    if (!o->screenshot.empty()) {
      if (image_format(o->screenshot) != ImageFormat::png)
        throw UsageError("--screenshot " + o->screenshot, "screenshots are PNG: name it .png");
      check_writable(o->screenshot);
      check_writable(o->screenshot + ".json");
    }
    ViewOptions v = *o;
    v.scene = args->scene;
    v.scene_options = args->options();
    v.device = dev->device;
    v.device_options.threads = dev->threads;
    if (dev->layout != "auto") v.device_options.layout = dev->resolved_layout();
    run_view(v);
  });
}

}  // namespace clrt

namespace clrt {

const char* view_controls() {
  return "controls:\n"
         "  W A S D        move forward, left, back, right (one step per press or key repeat)\n"
         "  Q E            move down, up\n"
         "  Shift          steps 5x longer\n"
         "  mouse drag     look around (left button)\n"
         "  scroll wheel   step length x1.25 or /1.25 per notch\n"
         "  R              reset the camera to the scene's\n"
         "  Space          play or pause the animation; [ ] step one frame back or forward\n"
         "  Tab            next runner: the host tracer, then each OpenCL device\n"
         "  P              screenshot: a PNG and its .json (camera, spp, device, time)\n"
         "  C              print the camera as a scene-JSON \"camera\" object\n"
         "  H              print these controls\n"
         "  Esc            quit (or close the window)\n";
}

const char* view_script_help() {
  return "--script FILE: one event per line, in order (# starts a comment):\n"
         "  frames N       wait until N frames of the view as it now stands (or later) are\n"
         "                 rendered, or until it stops refining (--spp-max)\n"
         "  sleep S        wait S seconds\n"
         "  key K          press and release key K: w a s d q e r p c h tab space [ ] escape,\n"
         "                 shift+K for a Shift step\n"
         "  drag DX DY     drag the mouse by DX, DY pixels with the left button held\n"
         "  scroll N       turn the scroll wheel N notches (negative: back)\n";
}

}  // namespace clrt
