#include "kernel_source.h"

#include <cctype>
#include <cstring>
#include <set>
#include <utility>
#include <vector>

#include "core/error.h"

namespace clrt {

const EmbeddedKernel* find_embedded_kernel(const std::string& name) {
  size_t count = 0;
  const EmbeddedKernel* files = embedded_kernels(count);
  for (size_t i = 0; i < count; ++i)
    if (name == files[i].name) return &files[i];
  return nullptr;
}

namespace {

/// For each line of text (split at '\n'), whether it starts outside any comment, string and
/// backslash continuation: the lines where the preprocessor looks for a directive.
std::vector<bool> directive_lines(const std::string& text) {
  enum State { code, block_comment, line_comment, string, character } state = code;
  std::vector<bool> lines{true};
  for (size_t i = 0; i < text.size(); ++i) {
    char c = text[i], next = i + 1 < text.size() ? text[i + 1] : '\0';
    if (c == '\\' && (next == '\n' || (next == '\r' && i + 2 < text.size() && text[i + 2] == '\n'))) {
      i += next == '\n' ? 1 : 2;  // backslash-newline: the next line continues this one, state and all
      lines.push_back(false);
    } else if (c == '\n') {
      if (state != block_comment) state = code;
      lines.push_back(state == code);
    } else if (state == code) {
      if (c == '/' && (next == '*' || next == '/')) {
        state = next == '*' ? block_comment : line_comment;
        ++i;
      } else if (c == '"' || c == '\'') {
        state = c == '"' ? string : character;
      }
    } else if (state == block_comment) {
      if (c == '*' && next == '/') state = code, ++i;
    } else if (state == string || state == character) {
      if (c == '\\')
        ++i;  // an escaped character (a backslash-newline was taken above)
      else if (c == (state == string ? '"' : '\''))
        state = code;
    }
  }
  return lines;
}

/// Position in line past blanks from `at`.
size_t skip_blanks(const std::string& line, size_t at) {
  while (at < line.size() && (line[at] == ' ' || line[at] == '\t' || line[at] == '\r')) ++at;
  return at;
}

/// Position past `# word` at the start of line (blanks allowed around '#'), or npos.
size_t after_directive(const std::string& line, const char* word) {
  size_t at = skip_blanks(line, 0);
  if (at >= line.size() || line[at] != '#') return std::string::npos;
  at = skip_blanks(line, at + 1);
  size_t n = std::strlen(word);
  if (line.compare(at, n, word) != 0) return std::string::npos;
  at += n;
  bool ident = at < line.size() && (std::isalnum(static_cast<unsigned char>(line[at])) || line[at] == '_');
  return ident ? std::string::npos : at;
}

/// The file of an `#include "file"` line and the position past its closing quote.
std::optional<std::pair<std::string, size_t>> quoted_include(const std::string& line) {
  size_t at = after_directive(line, "include");
  if (at == std::string::npos) return std::nullopt;
  at = skip_blanks(line, at);
  if (at >= line.size() || line[at] != '"') return std::nullopt;
  size_t close = line.find('"', at + 1);
  if (close == std::string::npos) return std::nullopt;
  return std::make_pair(line.substr(at + 1, close - at - 1), close + 1);
}

/// Whether line is `#pragma once`.
bool pragma_once(const std::string& line) {
  size_t at = after_directive(line, "pragma");
  if (at == std::string::npos || skip_blanks(line, at) == at) return false;
  at = skip_blanks(line, at);
  return line.compare(at, 4, "once") == 0 &&
         (at + 4 == line.size() || !std::isalnum(static_cast<unsigned char>(line[at + 4])));
}

/// Whether line is the directive `#word`.
bool is_directive(const std::string& line, const char* word) {
  return after_directive(line, word) != std::string::npos;
}

/// What a directive line does to the nesting of #if groups.
enum class Conditional { none, opens, continues, closes };

Conditional conditional(const std::string& line) {
  for (const char* word : {"if", "ifdef", "ifndef"})
    if (is_directive(line, word)) return Conditional::opens;
  for (const char* word : {"elif", "elifdef", "elifndef", "else"})
    if (is_directive(line, word)) return Conditional::continues;
  return is_directive(line, "endif") ? Conditional::closes : Conditional::none;
}

/// `#line number "file"` and a newline: the next line is that line of that file.
std::string line_directive(size_t number, const std::string& file) {
  std::string s = "#line " + std::to_string(number) + " \"";
  for (char c : file) s += c == '\\' || c == '"' ? std::string("\\") + c : std::string(1, c);
  return s + "\"\n";
}

class IncludeExpander {
 public:
  explicit IncludeExpander(const KernelLookup& lookup) : lookup_(lookup) {}

  /// Appends text (the file `name`) to out with its known quoted includes expanded.
  void expand(const std::string& name, const std::string& text, std::string& out) {
    stack_.push_back(name);
    std::vector<bool> directive = directive_lines(text);
    // One entry per #if of this file open at the line: whether lines were added in one of its
    // groups. A group the compiler skips skips the #line directives added in it too, so the
    // added lines count as this file's: each #elif, #else and #endif after them gets a #line
    // (itself an added line in the group it opens, so the next one gets one too).
    std::vector<bool> open_ifs;
    size_t start = 0;
    for (size_t n = 0; n < directive.size(); ++n) {
      size_t end = text.find('\n', start);
      bool last = end == std::string::npos;
      std::string line = text.substr(start, last ? std::string::npos : end - start);
      start = end + 1;
      auto include = directive[n] ? quoted_include(line) : std::nullopt;
      std::optional<std::string> included = include ? lookup_(include->first) : std::nullopt;
      if (!included) {
        bool renumber = false;
        Conditional c = directive[n] ? conditional(line) : Conditional::none;
        if (c == Conditional::opens) {
          open_ifs.push_back(false);
        } else if (c != Conditional::none && !open_ifs.empty()) {
          renumber = open_ifs.back();
          if (c == Conditional::closes) open_ifs.pop_back();
        } else if (directive[n] && pragma_once(line)) {  // honoured here, so not passed on to the compiler
          once_.insert(name);
          line.clear();
        }
        out += line;
        if (!last) out += '\n';
        if (renumber && !last) out += line_directive(n + 2, name);
        continue;
      }
      const std::string& file = include->first;
      if (!once_.count(file)) {
        for (const std::string& open : stack_)
          if (open == file) throw Error(name, "#include \"" + file + "\" is circular (" + chain(file) + ")");
        out += line_directive(1, file);
        expand(file, *included, out);
        if (out.back() != '\n') out += '\n';
        open_ifs.assign(open_ifs.size(), true);
      }
      // The rest of the directive's line (blanks or a comment) keeps the line's number.
      out += line_directive(n + 1, name) + line.substr(include->second);
      if (!last) out += '\n';
    }
    stack_.pop_back();
  }

 private:
  std::string chain(const std::string& file) const {
    std::string s;
    for (const std::string& open : stack_) s += open + " -> ";
    return s + file;
  }

  const KernelLookup& lookup_;
  std::vector<std::string> stack_;  ///< the files being expanded, outermost first
  std::set<std::string> once_;      ///< files that had #pragma once
};

}  // namespace

std::string expand_kernel_includes(const std::string& name, const KernelLookup& lookup) {
  std::optional<std::string> text = lookup(name);
  if (!text) throw Error(name, "no such kernel file");
  std::string out = line_directive(1, name);
  IncludeExpander(lookup).expand(name, *text, out);
  return out;
}

std::string built_in_kernel_source(const std::string& name) {
  KernelLookup built_in = [](const std::string& file) -> std::optional<std::string> {
    const EmbeddedKernel* k = find_embedded_kernel(file);
    return k ? std::optional<std::string>(k->text()) : std::nullopt;
  };
  if (!find_embedded_kernel(name)) throw Error("kernels/" + name, "no such kernel file built into clrt");
  return expand_kernel_includes(name, built_in);
}

}  // namespace clrt
