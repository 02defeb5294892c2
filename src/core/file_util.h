#pragma once
/// Small file helpers: paths, readability checks and atomic writes (temporary + rename), so a
/// failed command never leaves a half-written output behind.
#include <string>
#include <vector>

namespace clrt {

std::string parent_dir(const std::string& path);
/// Joins dir and a relative path; absolute paths are returned unchanged.
std::string join_path(const std::string& dir, const std::string& rel);
bool ends_with(const std::string& s, const std::string& suffix);
/// Throws Error(path, reason) unless path is a readable regular file.
void check_readable(const std::string& path);
std::string read_file(const std::string& path);
/// Writes data to path via a temporary file in the same directory and a rename.
void write_file_atomic(const std::string& path, const std::string& data);
void write_file_atomic(const std::string& path, const void* data, size_t size);

}  // namespace clrt
