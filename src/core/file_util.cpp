#include "file_util.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>
#include <filesystem>

#include "error.h"

namespace clrt {

std::string parent_dir(const std::string& path) {
  size_t p = path.find_last_of('/');
  if (p == std::string::npos) return ".";
  return p == 0 ? "/" : path.substr(0, p);
}

std::string join_path(const std::string& dir, const std::string& rel) {
  if (!rel.empty() && rel[0] == '/') return rel;
  if (dir.empty() || dir == ".") return rel;
  return dir.back() == '/' ? dir + rel : dir + "/" + rel;
}

bool ends_with(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() && s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

namespace {

/// What a file of this type is, for messages: "a directory", "a character device", ...
std::string kind_of(mode_t mode) {
  if (S_ISDIR(mode)) return "a directory";
  if (S_ISCHR(mode)) return "a character device";
  if (S_ISBLK(mode)) return "a block device";
  if (S_ISFIFO(mode)) return "a FIFO (named pipe)";
  if (S_ISSOCK(mode)) return "a socket";
  if (S_ISLNK(mode)) return "a symbolic link";
  return "not a regular file";
}

std::string not_regular(mode_t mode) { return "is " + kind_of(mode) + ", not a regular file"; }

bool acceptable(mode_t mode, Pipes pipes) {
  return S_ISREG(mode) || (pipes == Pipes::accepted && S_ISFIFO(mode));
}

std::string mib(size_t bytes) { return std::to_string(bytes >> 20) + " MiB"; }

}  // namespace

void check_readable(const std::string& path, Pipes pipes) {
  if (path.empty()) throw Error("(empty path)", "no file name given");
  struct stat st;
  if (stat(path.c_str(), &st) != 0) throw Error(path, std::strerror(errno));
  if (!acceptable(st.st_mode, pipes)) throw Error(path, not_regular(st.st_mode));
  if (access(path.c_str(), R_OK) != 0) throw Error(path, std::strerror(errno));
}

std::string read_file(const std::string& path, size_t max_bytes, Pipes pipes, const std::string& what) {
  check_readable(path, pipes);
  struct stat st;
  // A FIFO accepted as input is opened blocking, to wait for its writer as a shell user
  // expects; anything else without blocking, so a path swapped for a FIFO since the stat
  // cannot hang the open. fstat then checks what was actually opened.
  bool fifo = stat(path.c_str(), &st) == 0 && S_ISFIFO(st.st_mode) && pipes == Pipes::accepted;
  int fd = open(path.c_str(), O_RDONLY | O_NOCTTY | O_CLOEXEC | (fifo ? 0 : O_NONBLOCK));
  if (fd < 0) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
  auto fail = [&](const std::string& why) {
    close(fd);
    throw Error(path, why);
  };
  if (fstat(fd, &st) != 0) fail(std::string("cannot stat: ") + std::strerror(errno));
  if (!acceptable(st.st_mode, pipes)) fail(not_regular(st.st_mode));
  if (!fifo) fcntl(fd, F_SETFL, fcntl(fd, F_GETFL) & ~O_NONBLOCK);
  const std::string too_large = "is larger than the " + mib(max_bytes) + " limit for " + what;
  std::string data;
  if (S_ISREG(st.st_mode) && st.st_size > 0) {
    if (uintmax_t(st.st_size) > max_bytes) fail(too_large + " (" + std::to_string(st.st_size) + " bytes)");
    data.reserve(size_t(st.st_size));
  }
  char buf[1 << 16];
  for (;;) {
    ssize_t n = ::read(fd, buf, sizeof buf);
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) fail(std::string("read error: ") + std::strerror(errno));
    if (n == 0) break;
    if (size_t(n) > max_bytes - data.size()) fail(too_large);
    data.append(buf, size_t(n));
  }
  close(fd);
  return data;
}

size_t text_start(const std::string& text, const std::string& path) {
  auto starts_with = [&](const char* mark, size_t n) {
    return text.size() >= n && text.compare(0, n, mark, n) == 0;
  };
  if (starts_with("\xFF\xFE", 2) || starts_with("\xFE\xFF", 2) || starts_with("\0\0\xFE\xFF", 4))
    throw Error(path, "is UTF-16 or UTF-32 text (byte-order mark); save it as ASCII or UTF-8");
  size_t nul = text.find('\0');
  if (nul != std::string::npos) {
    size_t line = 1 + size_t(std::count(text.begin(), text.begin() + nul, '\n'));
    throw Error(path + ":" + std::to_string(line),
                "contains a NUL byte: binary data, or UTF-16/32 text without a byte-order mark");
  }
  return starts_with("\xEF\xBB\xBF", 3) ? 3 : 0;
}

void check_frame_pattern(const std::string& pattern, const std::string& where) {
  const std::string rule = "frame pattern '" + pattern +
                           "' needs exactly one integer conversion such as %04d (and %% for a percent sign)";
  auto digits = [&](size_t& i) {
    size_t first = i;
    while (i < pattern.size() && pattern[i] >= '0' && pattern[i] <= '9') ++i;
    if (i - first > 3) throw Error(where, rule + "; field width too large");
  };
  int conversions = 0;
  for (size_t i = 0; i < pattern.size(); ++i) {
    if (pattern[i] != '%') continue;
    if (++i < pattern.size() && pattern[i] == '%') continue;
    while (i < pattern.size() && std::strchr("-+ #0", pattern[i]) && pattern[i] != '\0') ++i;
    digits(i);
    if (i < pattern.size() && pattern[i] == '.') digits(++i);
    if (i >= pattern.size() || !std::strchr("diuxXo", pattern[i]) || pattern[i] == '\0')
      throw Error(where, rule);
    ++conversions;
  }
  if (conversions != 1) throw Error(where, rule);
}

namespace {

/// The file a write to `path` must replace: path itself, or for a symbolic link the file it
/// names (links followed one by one, each relative to its own directory, so a dangling link
/// still gives its target), with the directories on the way made canonical.
std::string write_target(const std::string& path) {
  namespace fs = std::filesystem;
  fs::path p(path);
  struct stat st;
  bool linked = false;
  for (int hops = 0; lstat(p.c_str(), &st) == 0 && S_ISLNK(st.st_mode); ++hops) {
    if (hops == 40) throw Error(path, "cannot write: too many levels of symbolic links");
    std::error_code ec;
    fs::path next = fs::read_symlink(p, ec);
    if (ec) throw Error(path, "cannot write: cannot read the symbolic link: " + ec.message());
    p = next.is_absolute() ? next : p.parent_path() / next;
    linked = true;
  }
  if (!linked) return path;
  std::error_code ec;
  fs::path resolved = fs::weakly_canonical(p, ec);
  return (ec ? p : resolved).string();
}

}  // namespace

std::string check_writable(const std::string& path) {
  if (path.empty()) throw Error("(empty path)", "no output file name given");
  if (path.back() == '/') throw Error(path, "cannot write: is a directory");
  // Decision: only regular files are written, /dev/null included among the refused (see the
  // header). Checked with stat only: opening a FIFO would block.
  std::string target = write_target(path);
  std::string via = target == path ? "" : "links to " + target + ", which ";
  struct stat st;
  if (stat(target.c_str(), &st) == 0 && !S_ISREG(st.st_mode))
    throw Error(path, "cannot write: " + via + not_regular(st.st_mode) +
                          " (clrt writes its outputs to regular files only)");
  std::string dir = parent_dir(target);
  if (stat(dir.c_str(), &st) != 0)
    throw Error(path, "cannot write: " + via + "is in " + dir + ": " + std::strerror(errno));
  if (!S_ISDIR(st.st_mode)) throw Error(path, "cannot write: " + via + "is in " + dir + ", which is not a directory");
  return target;
}

void write_file_atomic_pieces(const std::string& path, size_t head_bytes,
                              const std::function<void(const std::function<void(const void*, size_t)>&)>& body,
                              const std::function<std::string()>& head) {
  std::string target = check_writable(path);
  static std::atomic<unsigned> serial{0};
  std::string tmp = target + ".tmp" + std::to_string(getpid()) + "." + std::to_string(serial++);
  // O_EXCL: the temporary is a new file, never something already there (a link planted under
  // its name, say).
  int fd = open(tmp.c_str(), O_WRONLY | O_CREAT | O_EXCL | O_CLOEXEC, 0666);
  if (fd < 0) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
  struct Failed {
    int e;
  };
  auto write_at = [&](const void* data, size_t size, off_t* at) {
    const char* p = static_cast<const char*>(data);
    while (size > 0) {
      ssize_t k = at ? ::pwrite(fd, p, size, *at) : ::write(fd, p, size);
      if (k < 0 && errno == EINTR) continue;
      if (k <= 0) throw Failed{k < 0 ? errno : EIO};
      p += k, size -= size_t(k);
      if (at) *at += k;
    }
  };
  try {
    const std::string zeros(head_bytes, '\0');
    write_at(zeros.data(), zeros.size(), nullptr);
    body([&](const void* data, size_t size) { write_at(data, size, nullptr); });
    const std::string h = head();
    if (h.size() != head_bytes) throw Error(path, "internal: the header's size changed while writing");
    off_t at = 0;
    write_at(h.data(), h.size(), &at);
    if (::close(fd) != 0) {
      fd = -1;
      throw Failed{errno};
    }
    fd = -1;
    if (std::rename(tmp.c_str(), target.c_str()) != 0) throw Failed{errno};
  } catch (const Failed& f) {
    if (fd >= 0) ::close(fd);
    std::remove(tmp.c_str());
    throw Error(path, std::string("cannot write: ") + std::strerror(f.e));
  } catch (...) {
    if (fd >= 0) ::close(fd);
    std::remove(tmp.c_str());
    throw;
  }
}

void write_file_atomic(const std::string& path, const void* data, size_t size) {
  write_file_atomic_pieces(
      path, 0, [&](const std::function<void(const void*, size_t)>& put) { put(data, size); },
      [] { return std::string(); });
}

void write_file_atomic(const std::string& path, const std::string& data) {
  write_file_atomic(path, data.data(), data.size());
}

}  // namespace clrt
