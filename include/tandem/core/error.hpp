#pragma once
/// @file
/// tandem's error type for boundary checks.
///
/// Inputs from outside (files, CLI flags, C API arguments, LCM messages) are checked where they
/// enter; a bad one throws tandem::Error with a message that names what was wrong. Numerical
/// failures in the real-time path are never thrown: they are returned as status values.

#include <stdexcept>
#include <string>

namespace tandem {

/// A rejected input or an unusable model. what() says which input and why.
class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// Throws tandem::Error(message) unless `condition` holds. For boundary checks, always on.
inline void require(bool condition, const std::string& message) {
  if (!condition) throw Error(message);
}

}  // namespace tandem
