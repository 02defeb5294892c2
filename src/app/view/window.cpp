// clrt view's window (src/app/view.h): GLFW and OpenGL 1.1 (each frame goes up as a texture on
// one quad), a worker thread that renders through the public API, and the script player. Built
// when CMake finds GLFW and OpenGL; otherwise no_window.cpp stands in.
#include <GLFW/glfw3.h>
#include <clrt/clrt.h>
#include <clrt/files.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <deque>
#include <fstream>
#include <memory>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "../app.h"
#include "../view.h"

namespace clrt {

bool view_available() { return true; }

namespace {

// ---- small vector algebra on Double3 ---------------------------------------------------------
Double3 add(const Double3& a, const Double3& b) { return {a[0] + b[0], a[1] + b[1], a[2] + b[2]}; }
Double3 sub(const Double3& a, const Double3& b) { return {a[0] - b[0], a[1] - b[1], a[2] - b[2]}; }
Double3 mul(const Double3& a, double s) { return {a[0] * s, a[1] * s, a[2] * s}; }
double dot(const Double3& a, const Double3& b) { return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]; }
Double3 cross(const Double3& a, const Double3& b) {
  return {a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]};
}
double length(const Double3& a) { return std::sqrt(dot(a, a)); }
Double3 unit(const Double3& a) { return mul(a, 1 / length(a)); }
/// v turned by `degrees` about the unit axis (Rodrigues).
Double3 turn(const Double3& v, const Double3& axis, double degrees) {
  const double r = degrees * M_PI / 180, c = std::cos(r), s = std::sin(r);
  return add(add(mul(v, c), mul(cross(axis, v), s)), mul(axis, dot(axis, v) * (1 - c)));
}

/// The fly camera: an eye, a unit forward direction, the scene camera's up, and the distance
/// at which the target sits in front of the eye.
struct Fly {
  Double3 eye, forward, up;
  double distance = 1, fov_y = 45;

  static Fly of(const CameraView& c) {
    Fly f;
    f.eye = c.eye;
    const Double3 d = sub(c.target, c.eye);
    f.distance = length(d);
    f.forward = unit(d);
    f.up = unit(c.up);
    f.fov_y = c.fov_y;
    return f;
  }
  CameraView view(const CameraView& initial, bool moved) const {
    if (!moved) return initial;  // the scene's own camera, bit for bit
    return {eye, add(eye, mul(forward, distance)), up, fov_y};
  }
  Double3 right() const { return unit(cross(forward, up)); }
  /// Looks dx degrees right and dy degrees down; never straight along the up axis.
  void look(double dx, double dy) {
    Double3 f = turn(forward, up, -dx);
    Double3 g = turn(f, unit(cross(f, up)), -dy);
    if (std::fabs(dot(g, up)) < 0.995) f = g;
    forward = unit(f);
  }
};

/// The sRGB bytes the window shows: a table of the encoding at 2^16 steps of linear [0, 1]
/// (screenshots go through write_image, which encodes each value exactly as clrt render does).
Image8 display_srgb8(const Image& linear) {
  static const std::vector<uint8_t> table = [] {
    std::vector<uint8_t> t(65536);
    Image one{1, 1, {0, 0, 0}};
    for (size_t i = 0; i < t.size(); ++i) {
      one.rgb[0] = float(i) / 65535.0f;
      t[i] = to_srgb8(one).rgb[0];
    }
    return t;
  }();
  Image8 out{linear.width, linear.height, std::vector<uint8_t>(linear.rgb.size())};
  for (size_t i = 0; i < linear.rgb.size(); ++i) {
    const float c = std::min(1.0f, std::max(0.0f, linear.rgb[i]));  // NaN becomes 0
    out.rgb[i] = table[size_t(c * 65535.0f + 0.5f)];
  }
  return out;
}

/// One frame the worker rendered.
struct Frame {
  uint64_t index = 0;  ///< frames rendered before it, plus one
  Image linear;        ///< the mean of `spp` samples (what clrt render --spp spp writes)
  Image8 srgb;
  CameraView camera;
  int spp = 0;
  double time = 0;
  std::string device;
  double device_ms = 0;  ///< Device::render's part of it
  double render_ms = 0;  ///< the worker's time for it: the render, the accumulation and the sRGB encoding
  size_t rays = 0;
};

/// What the window asks the worker for. Any change of camera, time or runner starts the
/// accumulation again.
struct Request {
  CameraView camera;
  double time = 0;
  size_t runner = 0;
  uint64_t version = 0;
};

/// Renders on its own thread, one sample per frame, and keeps the latest frame for the window.
/// It owns the Scene and the Devices while it runs: the window thread touches neither.
class Worker {
 public:
  Worker(Scene& scene, Device first, const ViewOptions& o, std::vector<std::string> runners, size_t runner,
         bool animated)
      : scene_(scene), o_(o), runners_(std::move(runners)), animated_(animated) {
    device_ = std::make_unique<Device>(std::move(first));
    device_runner_ = runner;
    req_.runner = runner;
    thread_ = std::thread([this] { loop(); });
  }
  ~Worker() {
    {
      std::lock_guard<std::mutex> lock(m_);
      stop_ = true;
    }
    cv_.notify_all();
    thread_.join();
  }
  void request(const Request& r) {
    {
      std::lock_guard<std::mutex> lock(m_);
      const size_t runner = req_.runner;
      req_ = r;
      if (fell_back_) req_.runner = runner;  // the window learns of a fallback through take_error
    }
    cv_.notify_all();
  }
  /// The latest frame, once it is not `shown`, or after `ms` milliseconds whatever it is.
  std::shared_ptr<const Frame> next_frame(const std::shared_ptr<const Frame>& shown, double ms) {
    std::unique_lock<std::mutex> lock(m_);
    frame_cv_.wait_for(lock, std::chrono::duration<double, std::milli>(ms),
                       [&] { return frame_ != shown || !fatal_.empty() || !error_.empty(); });
    return frame_;
  }
  /// A device failure since the last call ("" when none), and the runner now in use.
  std::string take_error(size_t& runner) {
    std::lock_guard<std::mutex> lock(m_);
    std::string e;
    std::swap(e, error_);
    runner = req_.runner;
    fell_back_ = false;
    return e;
  }
  /// The latest frame (null before the first).
  std::shared_ptr<const Frame> latest() {
    std::lock_guard<std::mutex> lock(m_);
    return frame_;
  }
  /// Frames rendered for request version v or a later one.
  uint64_t frames_since(uint64_t v) {
    std::lock_guard<std::mutex> lock(m_);
    for (const auto& [version, first] : changes_)
      if (version >= v) return frame_->index - first + 1;
    return 0;
  }
  /// Whether it has nothing to do: the view is refined to --spp-max (or --exit-after's frames
  /// are done) and nothing changed since.
  bool idle() {
    std::lock_guard<std::mutex> lock(m_);
    return waiting_ && req_.version == version_ && req_.runner == device_runner_;
  }
  /// A failure the worker cannot recover from (the host tracer failed): it stopped.
  std::string fatal() {
    std::lock_guard<std::mutex> lock(m_);
    return fatal_;
  }

 private:
  void loop() {
    std::vector<float> sum;
    int k = 0;
    uint64_t& version = version_;
    uint64_t rendered = 0;
    for (;;) {
      Request r;
      {
        std::unique_lock<std::mutex> lock(m_);
        auto work = [&] {
          const bool budget = o_.exit_after == 0 || rendered < uint64_t(o_.exit_after);
          return budget && (req_.version != version || req_.runner != device_runner_ || k < o_.spp_max);
        };
        waiting_ = !work();
        cv_.wait(lock, [&] { return stop_ || work(); });
        waiting_ = false;
        if (stop_) return;
        r = req_;
      }
      std::string name = runners_[r.runner];
      try {
        // device_runner_ and version_ are read under the lock by the window thread (idle).
        auto settle = [&](size_t runner, uint64_t v) {
          std::lock_guard<std::mutex> lock(m_);
          device_runner_ = runner, version = v;
        };
        if (r.runner != device_runner_) {
          device_.reset();
          settle(~size_t(0), ~0ull);
          device_ = std::make_unique<Device>(runners_[r.runner], o_.device_options);
          settle(r.runner, ~0ull);
          std::printf("runner: %s\n", device_->name().c_str());
          std::fflush(stdout);
        }
        name = device_->name();
        if (r.version != version) {
          scene_.set_camera(r.camera.eye, r.camera.target, r.camera.up, r.camera.fov_y);
          if (animated_ && r.time != scene_.time()) scene_.set_time(r.time);
          if (scene_.pending()) scene_.update();
          sum.assign(3 * size_t(o_.width) * size_t(o_.height), 0.0f);
          k = 0;
          settle(r.runner, r.version);
        }
        RenderOptions ro;
        ro.width = o_.width, ro.height = o_.height;
        ro.spp = 1, ro.first_sample = k;
        auto f = std::make_shared<Frame>();
        f->linear.width = o_.width, f->linear.height = o_.height;
        f->linear.rgb.resize(sum.size());
        Timer t;
        const RenderStats st = device_->render(scene_, ro, f->linear.rgb.data());
        f->device_ms = t.ms();
        // The samples' sum in sample order, scaled once: what clrt render --spp k computes.
        ++k;
        const float scale = 1.0f / float(k);
        for (size_t i = 0; i < sum.size(); ++i) {
          sum[i] += f->linear.rgb[i];
          f->linear.rgb[i] = sum[i] * scale;
        }
        f->srgb = display_srgb8(f->linear);
        f->render_ms = t.ms();  // the whole frame: render, accumulation, sRGB
        f->camera = r.camera, f->spp = k, f->time = scene_.time(), f->device = name;
        f->rays = st.primary_rays + st.shadow_rays + st.secondary_rays;
        f->index = ++rendered;
        {
          std::lock_guard<std::mutex> lock(m_);
          if (changes_.empty() || changes_.back().first != r.version) changes_.emplace_back(r.version, f->index);
          if (changes_.size() > 64) changes_.pop_front();
          frame_ = std::move(f);
        }
        frame_cv_.notify_all();
      } catch (const std::exception& e) {
        std::lock_guard<std::mutex> lock(m_);
        if (r.runner == 0) {  // the host tracer itself: nothing to fall back to
          fatal_ = name + ": " + e.what();
          frame_cv_.notify_all();
          return;
        }
        error_ = e.what();  // clrt's errors name the device already
        req_.runner = 0;
        fell_back_ = true;
        device_.reset();
        device_runner_ = ~size_t(0);
        frame_cv_.notify_all();
      }
    }
  }

  Scene& scene_;
  const ViewOptions o_;
  const std::vector<std::string> runners_;
  const bool animated_;
  std::unique_ptr<Device> device_;
  size_t device_runner_ = 0;
  std::mutex m_;
  std::condition_variable cv_, frame_cv_;
  Request req_;
  std::shared_ptr<const Frame> frame_;
  std::deque<std::pair<uint64_t, uint64_t>> changes_;  ///< (request version, its first frame's index)
  std::string error_, fatal_;
  bool fell_back_ = false, stop_ = false, waiting_ = false;
  uint64_t version_ = ~0ull;  ///< the request version the accumulation is of
  std::thread thread_;
};

/// One line of a --script file.
struct ScriptEvent {
  enum class Kind { frames, sleep, key, drag, scroll } kind;
  double a = 0, b = 0;  ///< frames / seconds / drag dx, dy / notches
  int key = 0;
  bool shift = false;
};

int key_of(const std::string& name) {
  static const std::pair<const char*, int> keys[] = {
      {"w", GLFW_KEY_W},         {"a", GLFW_KEY_A},       {"s", GLFW_KEY_S},         {"d", GLFW_KEY_D},
      {"q", GLFW_KEY_Q},         {"e", GLFW_KEY_E},       {"r", GLFW_KEY_R},         {"p", GLFW_KEY_P},
      {"c", GLFW_KEY_C},         {"h", GLFW_KEY_H},       {"tab", GLFW_KEY_TAB},     {"space", GLFW_KEY_SPACE},
      {"[", GLFW_KEY_LEFT_BRACKET}, {"]", GLFW_KEY_RIGHT_BRACKET}, {"escape", GLFW_KEY_ESCAPE}};
  for (const auto& [n, k] : keys)
    if (name == n) return k;
  return -1;
}

std::vector<ScriptEvent> read_script(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw Error(path, "cannot read the script");
  std::vector<ScriptEvent> out;
  std::string line;
  for (int n = 1; std::getline(in, line); ++n) {
    line = line.substr(0, line.find('#'));
    std::istringstream words(line);
    std::string verb, extra;
    if (!(words >> verb)) continue;
    const std::string where = path + ":" + std::to_string(n);
    ScriptEvent e;
    auto number = [&](double& v, double lo, double hi, const char* what) {
      if (!(words >> v) || !(v >= lo && v <= hi))
        throw Error(where, std::string("'") + verb + "' needs " + what);
    };
    if (verb == "frames") {
      e.kind = ScriptEvent::Kind::frames;
      number(e.a, 1, 1e6, "a frame count from 1 to 1000000");
    } else if (verb == "sleep") {
      e.kind = ScriptEvent::Kind::sleep;
      number(e.a, 0, 3600, "seconds from 0 to 3600");
    } else if (verb == "key") {
      e.kind = ScriptEvent::Kind::key;
      std::string k;
      if (!(words >> k)) throw Error(where, "'key' needs a key name");
      if (k.rfind("shift+", 0) == 0) e.shift = true, k = k.substr(6);
      e.key = key_of(k);
      if (e.key < 0)
        throw Error(where, "unknown key '" + k + "' (w a s d q e r p c h tab space [ ] escape, shift+K)");
    } else if (verb == "drag") {
      e.kind = ScriptEvent::Kind::drag;
      number(e.a, -1e5, 1e5, "DX DY in pixels");
      number(e.b, -1e5, 1e5, "DX DY in pixels");
    } else if (verb == "scroll") {
      e.kind = ScriptEvent::Kind::scroll;
      number(e.a, -1000, 1000, "a number of notches");
    } else {
      throw Error(where, "unknown event '" + verb + "' (frames, sleep, key, drag, scroll)");
    }
    if (words >> extra) throw Error(where, "unexpected '" + extra + "' after the event");
    out.push_back(e);
  }
  return out;
}

std::string json_vec(const Double3& v) {
  char b[128];
  std::snprintf(b, sizeof b, "[%.9g, %.9g, %.9g]", v[0], v[1], v[2]);
  return b;
}

std::string camera_json(const CameraView& c) {
  char fov[32];
  std::snprintf(fov, sizeof fov, "%.9g", c.fov_y);
  return "{\"eye\": " + json_vec(c.eye) + ", \"target\": " + json_vec(c.target) + ", \"up\": " + json_vec(c.up) +
         ", \"fov_y\": " + fov + "}";
}

double upper_median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[v.size() / 2];
}

/// The window and what it shows; GLFW calls back into it on the main thread.
class Window {
 public:
  Window(const ViewOptions& o, Scene& scene) : o_(o), scene_(scene) {}

  void run() {
    const SceneInfo info = scene_.info();
    initial_ = scene_.camera();
    fly_ = Fly::of(initial_);
    const Double3 extent = sub(info.bounds_max, info.bounds_min);
    step_ = std::max(length(extent), 1e-6) / 100;
    animated_ = scene_.animated();
    fps_ = scene_.fps() > 0 ? scene_.fps() : 24;
    playing_ = animated_;
    if (!o_.script.empty()) script_ = read_script(o_.script);
    runners_.push_back("host");
    for (const DeviceInfo& d : list_devices()) runners_.push_back(d.spec);
    // The first runner opens here, so a bad --device fails before the window does.
    Device first(o_.device, o_.device_options);
    runner_ = 0;
    for (size_t i = 1; i < runners_.size(); ++i)
      if (first.name().rfind(runners_[i] + " ", 0) == 0) runner_ = i;
    std::printf("device: %s (%s)\nview: %dx%d, refining to %d spp while still; step %.6g (1/100 of the scene's "
                "diagonal; the scroll wheel scales it, Shift x5)\n",
                first.name().c_str(), first.why().c_str(), o_.width, o_.height, o_.spp_max, step_);
    std::fflush(stdout);

    open_window();
    Worker worker(scene_, std::move(first), o_, runners_, runner_, animated_);
    worker_ = &worker;
    request_.camera = initial_;
    request_.runner = runner_;
    worker.request(request_);
    loop();
    worker_ = nullptr;
    glfwDestroyWindow(window_);
    glfwTerminate();
    if (o_.stats) print_stats();
  }

 private:
  void open_window() {
    const char* display = std::getenv("DISPLAY");
    const char* wayland = std::getenv("WAYLAND_DISPLAY");
    if ((!display || !*display) && (!wayland || !*wayland))
      throw Error("view", "no display (DISPLAY is not set); clrt render writes images without one");
    glfwSetErrorCallback([](int, const char* what) { glfw_error() = what; });
    if (!glfwInit()) throw Error("view", "no display (GLFW cannot start: " + glfw_error() + ")");
    window_ = glfwCreateWindow(o_.width, o_.height, "clrt view", nullptr, nullptr);
    if (!window_) {
      glfwTerminate();
      throw Error("view", "no display (GLFW cannot open a window: " + glfw_error() + ")");
    }
    glfwMakeContextCurrent(window_);
    glfwSwapInterval(0);  // frames are shown when they are ready, not at the monitor's rate
    glfwSetWindowUserPointer(window_, this);
    glfwSetKeyCallback(window_, [](GLFWwindow* w, int key, int, int action, int mods) {
      if (action != GLFW_RELEASE) self(w).key(key, (mods & GLFW_MOD_SHIFT) != 0);
    });
    glfwSetMouseButtonCallback(window_, [](GLFWwindow* w, int button, int action, int) {
      if (button == GLFW_MOUSE_BUTTON_LEFT) self(w).dragging_ = action == GLFW_PRESS;
      glfwGetCursorPos(w, &self(w).mouse_x_, &self(w).mouse_y_);
    });
    glfwSetCursorPosCallback(window_, [](GLFWwindow* w, double x, double y) {
      Window& s = self(w);
      if (s.dragging_) s.drag(x - s.mouse_x_, y - s.mouse_y_);
      s.mouse_x_ = x, s.mouse_y_ = y;
    });
    glfwSetScrollCallback(window_, [](GLFWwindow* w, double, double dy) { self(w).scroll(dy); });
    glGenTextures(1, &texture_);
    glBindTexture(GL_TEXTURE_2D, texture_);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MIN_FILTER, GL_NEAREST);
    glTexParameteri(GL_TEXTURE_2D, GL_TEXTURE_MAG_FILTER, GL_NEAREST);  // pixels as they are: no filtering cost
    glPixelStorei(GL_UNPACK_ALIGNMENT, 1);
    glTexImage2D(GL_TEXTURE_2D, 0, GL_RGB8, o_.width, o_.height, 0, GL_RGB, GL_UNSIGNED_BYTE, nullptr);
    glEnable(GL_TEXTURE_2D);
  }
  static std::string& glfw_error() {
    static std::string e = "unknown error";
    return e;
  }
  static Window& self(GLFWwindow* w) { return *static_cast<Window*>(glfwGetWindowUserPointer(w)); }

  void changed() {
    request_.camera = fly_.view(initial_, moved_);
    request_.runner = runner_;
    request_.time = time_;
    request_.version++;
    worker_->request(request_);
  }

  void key(int k, bool shift) {
    const double s = step_ * speed_ * (shift ? 5 : 1);
    auto move = [&](const Double3& d) {
      fly_.eye = add(fly_.eye, mul(d, s));
      moved_ = true;
      changed();
    };
    switch (k) {
      case GLFW_KEY_W: move(fly_.forward); break;
      case GLFW_KEY_S: move(mul(fly_.forward, -1)); break;
      case GLFW_KEY_D: move(fly_.right()); break;
      case GLFW_KEY_A: move(mul(fly_.right(), -1)); break;
      case GLFW_KEY_E: move(fly_.up); break;
      case GLFW_KEY_Q: move(mul(fly_.up, -1)); break;
      case GLFW_KEY_R:
        fly_ = Fly::of(initial_), moved_ = false, speed_ = 1;
        changed();
        break;
      case GLFW_KEY_SPACE:
        if (animated_) playing_ = !playing_;
        break;
      case GLFW_KEY_LEFT_BRACKET:
      case GLFW_KEY_RIGHT_BRACKET:
        if (animated_) {
          playing_ = false;
          const double frame = std::floor(time_ * fps_ + 1e-9) + (k == GLFW_KEY_RIGHT_BRACKET ? 1 : -1);
          time_ = std::max(0.0, frame / fps_);
          changed();
        }
        break;
      case GLFW_KEY_TAB:
        runner_ = (runner_ + 1) % runners_.size();
        changed();
        break;
      case GLFW_KEY_P: screenshot(next_screenshot_path()); break;
      case GLFW_KEY_C: std::printf("\"camera\": %s\n", camera_json(request_.camera).c_str()); break;
      case GLFW_KEY_H: std::printf("%s", view_controls()); break;
      case GLFW_KEY_ESCAPE: glfwSetWindowShouldClose(window_, GLFW_TRUE); break;
      default: break;
    }
    std::fflush(stdout);
  }
  void drag(double dx, double dy) {
    if (dx == 0 && dy == 0) return;
    fly_.look(0.2 * dx, 0.2 * dy);
    moved_ = true;
    changed();
  }
  void scroll(double notches) { speed_ *= std::pow(1.25, notches); }

  std::string next_screenshot_path() {
    std::string stem = o_.screenshot.empty() ? "clrt_view" : o_.screenshot.substr(0, o_.screenshot.size() - 4);
    char n[16];
    std::snprintf(n, sizeof n, "_%03d.png", shots_++);
    return stem + n;
  }
  void screenshot(const std::string& path) {
    // The newest frame (the one the window shows next, if not already).
    const std::shared_ptr<const Frame> latest = worker_->latest();
    if (!latest) {
      std::printf("screenshot: no frame yet\n");
      return;
    }
    const Frame& f = *latest;
    write_image(f.linear, path);
    char time[32];
    std::snprintf(time, sizeof time, "%.9g", f.time);
    write_file_atomic(path + ".json", "{\"scene\": \"" + o_.scene + "\", \"camera\": " + camera_json(f.camera) +
                                          ", \"spp\": " + std::to_string(f.spp) + ", \"width\": " +
                                          std::to_string(f.linear.width) + ", \"height\": " +
                                          std::to_string(f.linear.height) + ", \"device\": \"" + f.device +
                                          "\", \"time\": " + time + "}\n");
    std::printf("wrote %s (%d spp, %s)\n", path.c_str(), f.spp, f.device.c_str());
    std::fflush(stdout);
  }

  /// Plays the script up to the first event that must wait.
  void play_script() {
    while (next_event_ < script_.size()) {
      const ScriptEvent& e = script_[next_event_];
      const auto now = std::chrono::steady_clock::now();
      if (e.kind == ScriptEvent::Kind::frames || e.kind == ScriptEvent::Kind::sleep) {
        if (!waiting_) {
          waiting_ = true, wait_start_ = now, wait_version_ = request_.version;
          return;
        }
        // A frame count is done too when the view stopped refining: no more frames come.
        const bool done = e.kind == ScriptEvent::Kind::frames
                              ? worker_->frames_since(wait_version_) >= uint64_t(e.a) || worker_->idle()
                              : std::chrono::duration<double>(now - wait_start_).count() >= e.a;
        if (!done) return;
        waiting_ = false;
      } else if (e.kind == ScriptEvent::Kind::key) {
        key(e.key, e.shift);
      } else if (e.kind == ScriptEvent::Kind::drag) {
        drag(e.a, e.b);
      } else {
        scroll(e.a);
      }
      ++next_event_;
    }
  }

  void show(const Frame& f) {
    Timer t;
    glBindTexture(GL_TEXTURE_2D, texture_);
    glTexSubImage2D(GL_TEXTURE_2D, 0, 0, 0, f.srgb.width, f.srgb.height, GL_RGB, GL_UNSIGNED_BYTE, f.srgb.rgb.data());
    upload_ms_.push_back(t.ms());
    t.reset();
    int w = 0, h = 0;
    glfwGetFramebufferSize(window_, &w, &h);
    glViewport(0, 0, w, h);
    glClear(GL_COLOR_BUFFER_BIT);
    // The image's first row is its top: texture row 0 at the top of the window.
    glBegin(GL_QUADS);
    glTexCoord2f(0, 1), glVertex2f(-1, -1);
    glTexCoord2f(1, 1), glVertex2f(1, -1);
    glTexCoord2f(1, 0), glVertex2f(1, 1);
    glTexCoord2f(0, 0), glVertex2f(-1, 1);
    glEnd();
    glfwSwapBuffers(window_);
    present_ms_.push_back(t.ms());
  }

  void loop() {
    auto last_title = std::chrono::steady_clock::now(), last_tick = last_title;
    std::vector<double> second_ms;
    size_t second_rays = 0;
    while (!glfwWindowShouldClose(window_)) {
      Timer t;
      glfwPollEvents();
      play_script();
      events_ms_.push_back(t.ms());
      double busy = t.ms();  // the window's own work in this loop (not its wait for a frame)
      const auto now = std::chrono::steady_clock::now();
      if (playing_) {
        time_ += std::chrono::duration<double>(now - last_tick).count();
        changed();
      }
      last_tick = now;
      size_t runner = 0;
      const std::string error = worker_->take_error(runner);
      if (!error.empty()) {
        std::fprintf(stderr, "clrt view: %s; falling back to the host tracer\n", error.c_str());
        glfwSetWindowTitle(window_, ("clrt view: error: " + error + " (now on the host tracer)").c_str());
        runner_ = runner;
        error_until_ = now + std::chrono::seconds(3);
      }
      const std::string fatal = worker_->fatal();
      if (!fatal.empty()) throw Error("view", fatal);
      // Waits for the worker's next frame, but never long: events are handled every 4 ms.
      busy += t.ms();
      std::shared_ptr<const Frame> f = worker_->next_frame(shown_, 4);
      t.reset();
      if (f && f != shown_) {
        show(*f);
        const auto shown_at = std::chrono::steady_clock::now();
        if (++shown_count_ == kWarmup) measure_start_ = shown_at;
        if (shown_count_ > kWarmup) {
          interval_ms_.push_back(std::chrono::duration<double, std::milli>(shown_at - last_shown_).count());
          frame_ms_.push_back(f->render_ms);
          device_ms_.push_back(f->device_ms);
        }
        last_shown_ = shown_at;
        shown_ = f;
        second_ms.push_back(f->render_ms);
        second_rays += f->rays;
        if (o_.exit_after > 0 && f->index >= uint64_t(o_.exit_after)) {
          screenshot(o_.screenshot);
          break;
        }
      }
      if (now - last_title >= std::chrono::seconds(1) && shown_ && now >= error_until_) {
        double ms = 0;
        for (double m : second_ms) ms += m;
        char title[512];
        std::snprintf(title, sizeof title, "clrt view: %s | %s | %.1f ms/frame | %s Mrays/s | %d spp | %dx%d",
                      o_.scene.c_str(), shown_->device.c_str(), second_ms.empty() ? 0.0 : ms / second_ms.size(),
                      format_significant(ms > 0 ? second_rays / (ms * 1e3) : 0.0).c_str(), shown_->spp, o_.width,
                      o_.height);
        glfwSetWindowTitle(window_, title);
        second_ms.clear(), second_rays = 0;
        last_title = now;
      }
      if (shown_count_ >= kWarmup) window_ms_ += busy + t.ms();
    }
    measure_end_ = std::chrono::steady_clock::now();
  }

  /// The frames after the first kWarmup shown (kernel builds, caches): how often a new frame
  /// came, what one cost the worker, and how much of the time the window's own work took.
  void print_stats() const {
    if (interval_ms_.empty()) {
      std::printf("view stats: fewer than %d frames shown: nothing measured\n", kWarmup + 1);
      return;
    }
    const double wall = std::chrono::duration<double, std::milli>(measure_end_ - measure_start_).count();
    std::printf("view stats: %zu frames after %d of warm-up: a new frame every %.2f ms (median; %.1f frames/s), the "
                "worker's frame %.2f ms (median; %.2f of it in Device::render); window: upload %.3f ms and present %.3f ms a frame, events %.3f "
                "ms a loop (medians); the window's own work %.1f%% of the time\n",
                interval_ms_.size(), kWarmup, upper_median(interval_ms_), 1000 / upper_median(interval_ms_), upper_median(frame_ms_), upper_median(device_ms_),
                upper_median(upload_ms_), upper_median(present_ms_), upper_median(events_ms_), wall > 0 ? 100 * window_ms_ / wall : 0.0);
  }
  static constexpr int kWarmup = 10;

  const ViewOptions& o_;
  Scene& scene_;
  GLFWwindow* window_ = nullptr;
  GLuint texture_ = 0;
  Worker* worker_ = nullptr;
  std::vector<std::string> runners_;
  size_t runner_ = 0;
  CameraView initial_;
  Fly fly_;
  bool moved_ = false, dragging_ = false;
  double step_ = 1, speed_ = 1, mouse_x_ = 0, mouse_y_ = 0;
  bool animated_ = false, playing_ = false;
  double fps_ = 24, time_ = 0;
  Request request_;
  std::shared_ptr<const Frame> shown_;
  int shots_ = 0;
  std::vector<ScriptEvent> script_;
  size_t next_event_ = 0;
  bool waiting_ = false;
  std::chrono::steady_clock::time_point wait_start_, error_until_;
  uint64_t wait_version_ = 0;  ///< the request a `frames` event counts frames of (or of later ones)
  std::vector<double> upload_ms_, present_ms_, events_ms_, interval_ms_, frame_ms_, device_ms_;
  int shown_count_ = 0;
  double window_ms_ = 0;
  std::chrono::steady_clock::time_point last_shown_, measure_start_, measure_end_;
};

}  // namespace

void run_view(const ViewOptions& o) {
  Scene scene = Scene::load(o.scene, o.scene_options);
  Window window(o, scene);
  window.run();
}

}  // namespace clrt
