#pragma once
/// Small file helpers: paths, readability checks and atomic writes (temporary + rename), so a
/// failed command never leaves a half-written output behind.
#include <string>
#include <vector>

namespace clrt {

/// Directory part of path: "." for a bare name, "/" for a file in the root.
std::string parent_dir(const std::string& path);
/// Joins dir and a relative path; absolute paths are returned unchanged.
std::string join_path(const std::string& dir, const std::string& rel);
/// Whether s ends with suffix (case-sensitive).
bool ends_with(const std::string& s, const std::string& suffix);
/// Throws Error(path, reason) unless path is a readable regular file (or a pipe, which ends).
/// Devices such as /dev/zero, sockets and directories are refused: reading them never ends or
/// means nothing.
void check_readable(const std::string& path);
/// Whole file contents; throws Error(path, reason) as check_readable does.
std::string read_file(const std::string& path);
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
void write_file_atomic(const std::string& path, const std::string& data);
/// The same for size bytes at data.
void write_file_atomic(const std::string& path, const void* data, size_t size);

}  // namespace clrt
