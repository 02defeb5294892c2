#pragma once
/// The kernel sources built into the library: every file of kernels/ embedded at build time
/// (cmake/embed_kernels.cmake), and the one source text clBuildProgram gets for a kernel file,
/// its quoted #include lines expanded on the host, so an installed binary needs no kernel folder.
#include <cstddef>
#include <functional>
#include <optional>
#include <string>

namespace clrt {

/// One file of kernels/ as it was at build time.
struct EmbeddedKernel {
  const char* name;  ///< file name within kernels/, e.g. "rt_types.h"
  const char* data;  ///< its bytes, exactly as on disk (followed by a zero byte)
  size_t size;       ///< number of bytes, the zero byte not counted
  /// The file's text.
  std::string text() const { return std::string(data, size); }
};

/// Every file of kernels/ (*.cl and *.h) built into the library, sorted by name; count gets
/// their number. Defined in the generated embedded_kernels.cpp.
const EmbeddedKernel* embedded_kernels(size_t& count);

/// The built-in file of that name, or nullptr when there is none.
const EmbeddedKernel* find_embedded_kernel(const std::string& name);

/// A file's text by its name in an #include, or nothing when there is no such file.
using KernelLookup = std::function<std::optional<std::string>(const std::string& name)>;

/// The text of kernel file `name` (from lookup) with every quoted `#include "file"` that
/// lookup knows replaced by that file's expanded text, each time the line appears, as the
/// preprocessor does: the included text stays inside any #if around the line, and include
/// guards, which are kept, leave a second copy empty. Headers without a guard (rt_trace.h is
/// meant to be included once per precision) are therefore right too. A file with
/// `#pragma once` is expanded only where it first appears. #line directives before and after
/// each included text, and after the #elif, #else and #endif that follow one in an #if (a
/// skipped group skips its #line directives too), keep compiler messages and __LINE__ naming
/// the file and line they come from.
/// Lines inside block comments or continued from the line before are no directives and are
/// left alone, and so are <...> includes and quoted ones lookup does not know (the compiler
/// reports those it reaches). Throws Error naming the file when `name` is unknown or an
/// include is circular.
std::string expand_kernel_includes(const std::string& name, const KernelLookup& lookup);

/// expand_kernel_includes over the built-in files: the source of kernels/ file `name` when
/// no CLRT_KERNEL_DIR is set. Throws Error when `name` is not built in.
std::string built_in_kernel_source(const std::string& name);

}  // namespace clrt
