#pragma once
// Three error tiers (see README, "Errors"):
//   assert(...)            a programmer bug; never triggered by user data.
//   throw InputError       bad input (file, JSON, photo, request); the CLI prints it,
//                          the server answers 4xx with the message.
//   std::optional / result an expected failure ("no sphere found").
#include <sstream>
#include <stdexcept>
#include <string>

namespace glint {

// Bad input. The message names the input and the field at fault.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

}  // namespace glint

// GLINT_THROW_INPUT("lights.lp:4: zero direction for photo " << name);
#define GLINT_THROW_INPUT(stream_expr)                \
  do {                                                \
    std::ostringstream glint_error_stream_;           \
    glint_error_stream_ << stream_expr;               \
    throw ::glint::InputError(glint_error_stream_.str()); \
  } while (false)

#define GLINT_CHECK_INPUT(cond, stream_expr) \
  do {                                       \
    if (!(cond)) GLINT_THROW_INPUT(stream_expr); \
  } while (false)
