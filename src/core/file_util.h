#pragma once
/// Small file helpers: paths and readability checks. The atomic writes and frame patterns are
/// public (include/clrt/files.h).
#include <clrt/files.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

namespace clrt {

/// Directory part of path: "." for a bare name, "/" for a file in the root.
std::string parent_dir(const std::string& path);
/// Joins dir and a relative path; absolute paths are returned unchanged.
std::string join_path(const std::string& dir, const std::string& rel);
/// Whether s ends with suffix (case-sensitive).
bool ends_with(const std::string& s, const std::string& suffix);
/// Whether a reader accepts a pipe (an anonymous one such as bash's <(...) or a named FIFO) as
/// well as a regular file. Files the user names on the command line or in the scene may be
/// pipes; files found through other files (an OBJ's mtllib, a material's texture) must be
/// regular files, since opening a FIFO nobody writes to blocks for ever.
enum class Pipes { accepted, refused };
/// Throws Error(path, reason) unless path is a readable regular file (or a pipe, where
/// accepted). Devices such as /dev/zero, sockets and directories are refused, naming what the
/// path is ("is a character device, not a regular file"): reading them never ends or means
/// nothing. Uses stat only, so nothing is opened.
void check_readable(const std::string& path, Pipes pipes = Pipes::accepted);
/// Whole file contents; throws Error(path, reason) as check_readable does, and when the file
/// holds more than max_bytes ("is larger than the 64 MiB limit for ..."; `what` names the kind
/// of file in that message). The file is opened without blocking on a FIFO and checked again
/// after opening, so a path swapped for a device in between is refused too.
std::string read_file(const std::string& path, size_t max_bytes = SIZE_MAX, Pipes pipes = Pipes::accepted,
                      const std::string& what = "a file");
/// Size limits of the readers with one (bytes): MTL files, textures and scene JSON. Meshes,
/// ray files and BVH caches have none: their size is the user's data.
/// write_file_atomic (clrt/files.h) from pieces, for outputs too large to assemble first:
/// head_bytes zero bytes, then every piece body(put) hands to put(data, size), written as it
/// comes; then head() overwrites the first head_bytes (a header whose checksum covers what
/// follows). The same temporary file, rename and one-line errors; an exception from body or
/// head leaves no file either.
void write_file_atomic_pieces(const std::string& path, size_t head_bytes,
                              const std::function<void(const std::function<void(const void*, size_t)>&)>& body,
                              const std::function<std::string()>& head);

constexpr size_t kMaxMtlBytes = size_t(64) << 20;
constexpr size_t kMaxTextureBytes = size_t(256) << 20;
constexpr size_t kMaxSceneBytes = size_t(1) << 30;
/// Offset where the text proper starts: past a UTF-8 byte-order mark, else 0. Throws
/// Error("path:line", ...) for a UTF-16 or UTF-32 byte-order mark or a NUL byte anywhere, which
/// mean the file is binary or in an encoding the text loaders cannot read.
size_t text_start(const std::string& text, const std::string& path);

}  // namespace clrt
