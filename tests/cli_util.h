#pragma once
/// Test helpers for files and the clrt command line: a self-removing temporary directory, and
/// running clrt with its exit status, stdout and stderr captured, checked against the contracts
/// for refused input (status 1, exactly one line on stderr naming the file at fault) and for
/// usage errors (status 2, exactly one line on stderr).
#include <doctest/doctest.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

namespace clrt::test {

/// A fresh directory under $TMPDIR (or /tmp), removed with everything in it at scope exit.
class TempDir {
 public:
  explicit TempDir(const std::string& prefix = "clrt_test") {
    const char* base = std::getenv("TMPDIR");
    std::string pattern = std::string(base && *base ? base : "/tmp") + "/" + prefix + "_XXXXXX";
    std::vector<char> buf(pattern.begin(), pattern.end());
    buf.push_back('\0');
    REQUIRE_MESSAGE(mkdtemp(buf.data()) != nullptr, "cannot create a temporary directory from " << pattern);
    path_ = buf.data();
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  const std::string& path() const { return path_; }
  /// Writes `data` to name (relative to the directory, parents created) and returns its path.
  std::string write(const std::string& name, const std::string& data) const {
    std::string p = path_ + "/" + name;
    std::filesystem::create_directories(std::filesystem::path(p).parent_path());
    std::ofstream out(p, std::ios::binary);
    out << data;
    REQUIRE_MESSAGE(out.good(), "cannot write " << p);
    return p;
  }
  /// Names of the entries in the directory, sorted.
  std::vector<std::string> list(const std::string& sub = "") const {
    std::vector<std::string> names;
    for (const auto& e : std::filesystem::directory_iterator(path_ + sub))
      names.push_back(e.path().filename());
    std::sort(names.begin(), names.end());
    return names;
  }

 private:
  std::string path_;
};

inline std::string quote(const std::string& s) {
  std::string q = "'";
  for (char c : s) q += c == '\'' ? "'\\''" : std::string(1, c);
  return q + "'";
}

inline std::string slurp(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

struct Result {
  int status = -1;  ///< exit status, or -1 when killed by a signal
  std::string out, err;
  std::string command;
};

/// Runs clrt with the arguments (each quoted) and captures its exit status, stdout and stderr
/// in files of `dir`, which are removed again.
/// `env`: VAR=value words put before the command (through env(1)), e.g. "POCL_MEMORY_LIMIT=1".
/// `binary`: another clrt than the one built (e.g. a copy of it).
inline Result run(const TempDir& dir, const std::vector<std::string>& args, const std::string& env = "",
                  const std::string& binary = CLRT_BINARY) {
  Result r;
  r.command = (env.empty() ? "" : "env " + env + " ") + quote(binary);
  for (const std::string& a : args) r.command += " " + quote(a);
  std::string out = dir.path() + "/.stdout", err = dir.path() + "/.stderr";
  int raw = std::system((r.command + " >" + quote(out) + " 2>" + quote(err) + " </dev/null").c_str());
  r.status = raw != -1 && WIFEXITED(raw) ? WEXITSTATUS(raw) : -1;
  r.out = slurp(out);
  r.err = slurp(err);
  std::filesystem::remove(out);
  std::filesystem::remove(err);
  return r;
}

/// Checks a failed run: status exactly `status`, stderr exactly one line that contains every
/// part of `also`.
inline void check_one_line(const Result& r, int status, const std::vector<std::string>& also) {
  INFO("command: " << r.command);
  CHECK_MESSAGE(r.status == status,
                "exit status " << r.status << ", expected " << status << "; stderr: " << r.err);
  size_t lines = size_t(std::count(r.err.begin(), r.err.end(), '\n'));
  CHECK_MESSAGE((lines == 1 && !r.err.empty() && r.err.back() == '\n'),
                "stderr is " << lines << " lines, expected exactly one: \"" << r.err << "\"");
  for (const std::string& a : also)
    CHECK_MESSAGE(r.err.find(a) != std::string::npos,
                  "stderr \"" << r.err << "\" does not contain '" << a << "'");
}

/// Checks the contract for a refused input: status exactly 1, stderr exactly one line that
/// contains `names` (the file at fault) and every part of `also`.
inline void check_refused(const Result& r, const std::string& names,
                          const std::vector<std::string>& also = {}) {
  INFO("command: " << r.command);
  CHECK_MESSAGE(r.err.find(names) != std::string::npos, "stderr \"" << r.err << "\" does not name " << names);
  check_one_line(r, 1, also);
}

/// Checks the contract for a usage error (the command line itself is wrong: a bad option
/// value, an unknown or missing option, no subcommand, an extra argument): status exactly 2,
/// stderr exactly one line "clrt...: ..." that contains every part of `also`, stdout empty.
inline void check_usage_error(const Result& r, const std::vector<std::string>& also = {}) {
  INFO("command: " << r.command);
  CHECK_MESSAGE(r.err.rfind("clrt", 0) == 0, "stderr \"" << r.err << "\" does not start with clrt");
  CHECK_MESSAGE(r.out.empty(), "stdout is not empty: \"" << r.out << "\"");
  check_one_line(r, 2, also);
}

}  // namespace clrt::test
