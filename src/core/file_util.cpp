#include "file_util.h"

#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cstdio>
#include <cstring>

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

void check_readable(const std::string& path) {
  if (path.empty()) throw Error("(empty path)", "no file name given");
  struct stat st;
  if (stat(path.c_str(), &st) != 0) throw Error(path, std::strerror(errno));
  if (S_ISDIR(st.st_mode)) throw Error(path, "is a directory, not a file");
  if (!S_ISREG(st.st_mode) && !S_ISFIFO(st.st_mode)) throw Error(path, "is not a regular file");
  if (access(path.c_str(), R_OK) != 0) throw Error(path, std::strerror(errno));
}

std::string read_file(const std::string& path) {
  check_readable(path);
  FILE* f = std::fopen(path.c_str(), "rb");
  if (!f) throw Error(path, std::string("cannot open for reading: ") + std::strerror(errno));
  std::string data;
  struct stat st;
  if (fstat(fileno(f), &st) == 0 && S_ISREG(st.st_mode) && st.st_size > 0) {
    data.resize(size_t(st.st_size));
    data.resize(std::fread(&data[0], 1, data.size(), f));
  }
  char buf[1 << 16];
  size_t n;
  while ((n = std::fread(buf, 1, sizeof buf, f)) > 0) data.append(buf, n);
  int e = errno;
  bool failed = std::ferror(f) != 0;
  std::fclose(f);
  if (failed) throw Error(path, std::string("read error: ") + std::strerror(e));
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

void write_file_atomic(const std::string& path, const void* data, size_t size) {
  if (path.empty()) throw Error("(empty path)", "no output file name given");
  if (path.back() == '/') throw Error(path, "cannot write: is a directory");
  static std::atomic<unsigned> serial{0};
  std::string tmp = path + ".tmp" + std::to_string(getpid()) + "." + std::to_string(serial++);
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw Error(path, std::string("cannot write: ") + std::strerror(errno));
  bool ok = std::fwrite(data, 1, size, f) == size;
  int e = errno;
  if (std::fclose(f) != 0 && ok) ok = false, e = errno;
  if (ok && std::rename(tmp.c_str(), path.c_str()) != 0) ok = false, e = errno;
  if (!ok) {
    std::remove(tmp.c_str());
    throw Error(path, std::string("cannot write: ") + std::strerror(e));
  }
}

void write_file_atomic(const std::string& path, const std::string& data) {
  write_file_atomic(path, data.data(), data.size());
}

}  // namespace clrt
