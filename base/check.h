#pragma once

#include <sstream>
#include <stdexcept>
#include <string>

namespace tevir {

/// Thrown by TEVIR_THROW_UNLESS when a caller breaks an API precondition.
class InvalidArgument : public std::invalid_argument {
 public:
  using std::invalid_argument::invalid_argument;
};

/// Thrown by TEVIR_DEMAND when an internal invariant does not hold (a bug in tevir).
class InternalError : public std::logic_error {
 public:
  using std::logic_error::logic_error;
};

namespace internal {

// Concatenates the streamable arguments into one message.
template <typename... Args>
std::string Concat(const Args&... args) {
  std::ostringstream out;
  (out << ... << args);
  return out.str();
}

}  // namespace internal
}  // namespace tevir

/// Checks a precondition at an API boundary; always on. Throws tevir::InvalidArgument whose
/// message names the failed condition, followed by the streamed context arguments.
#define TEVIR_THROW_UNLESS(cond, ...)                                         \
  do {                                                                        \
    if (!(cond)) {                                                            \
      throw ::tevir::InvalidArgument(::tevir::internal::Concat(__VA_ARGS__)); \
    }                                                                         \
  } while (false)

/// Checks an internal invariant; always on. Throws tevir::InternalError with the location.
#define TEVIR_DEMAND(cond)                                                                    \
  do {                                                                                        \
    if (!(cond)) {                                                                            \
      throw ::tevir::InternalError(                                                           \
          ::tevir::internal::Concat(__FILE__, ":", __LINE__, ": invariant failed: ", #cond)); \
    }                                                                                         \
  } while (false)
