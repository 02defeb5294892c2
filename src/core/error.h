#pragma once
#include <stdexcept>
#include <string>

namespace clrt {

/// The one error type: "where: what is wrong". The command line prints what() on one line
/// and exits with status 1.
class Error : public std::runtime_error {
 public:
  explicit Error(const std::string& message) : std::runtime_error(message) {}
  Error(const std::string& where, const std::string& what)
      : std::runtime_error(where + ": " + what) {}
};

}  // namespace clrt
