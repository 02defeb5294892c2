#pragma once
/// Small file helpers: paths, readability checks and atomic writes (temporary + rename), so a
/// failed command never leaves a half-written output behind.
#include <cstdint>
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
constexpr size_t kMaxMtlBytes = size_t(64) << 20;
constexpr size_t kMaxTextureBytes = size_t(256) << 20;
constexpr size_t kMaxSceneBytes = size_t(1) << 30;
/// Offset where the text proper starts: past a UTF-8 byte-order mark, else 0. Throws
/// Error("path:line", ...) for a UTF-16 or UTF-32 byte-order mark or a NUL byte anywhere, which
/// mean the file is binary or in an encoding the text loaders cannot read.
size_t text_start(const std::string& text, const std::string& path);
/// Checks a printf pattern for numbered files (frame sequences): exactly one integer
/// conversion such as %04d, %% for a literal percent sign, nothing else; so that formatting
/// it with one int is safe. Throws Error(where, ...) otherwise.
void check_frame_pattern(const std::string& pattern, const std::string& where);
/// Writes data to path via a temporary file in the same directory and a rename; on any
/// failure the temporary is removed and Error(path, "cannot write: reason") thrown, so the
/// path holds either its old contents or all of the new.
/// A symbolic link is followed (through chains, relative to each link's directory): the file
/// it names is written atomically (temporary in that file's directory) and the link stays; a
/// dangling link whose target directory exists creates its target. A path that is, or links
/// to, anything but a regular file (directory, device, FIFO, socket) is refused before anything
/// is written, naming what it is. That includes /dev/null: clrt never opens a device or FIFO
/// for writing (a FIFO would block; a rename would replace the device node when run as root),
/// so outputs are regular files only and discarding one means writing it to a scratch file.
void write_file_atomic(const std::string& path, const std::string& data);
/// The checks write_file_atomic makes before writing, for commands to run before their work so
/// a bad output path fails fast: throws Error(path, "cannot write: ...") for what
/// write_file_atomic refuses, or when the directory to write in does not exist. Returns the
/// file that would be replaced (path, or a symbolic link's resolved target). Uses stat only.
std::string check_writable(const std::string& path);
/// The same for size bytes at data.
void write_file_atomic(const std::string& path, const void* data, size_t size);

}  // namespace clrt
