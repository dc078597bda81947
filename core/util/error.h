#pragma once
// Three error tiers (see the README, "Layers and code map"):
//   GLINT_CHECK(...)       a programmer bug; never triggered by user data. On in every
//                          build type: prints file:line and the message, then aborts.
//   throw InputError       bad input (file, JSON, photo, request); the CLI prints it,
//                          the server answers 4xx with the message.
//   std::optional / result an expected failure ("no sphere found").
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <stdexcept>
#include <string>

namespace glint {

// Bad input. The message names the input and the field at fault.
class InputError : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

namespace internal {

// GLINT_CHECK's failure: "file:line: check failed: condition: message", then abort.
[[noreturn]] inline void CheckFailed(const char* file, int line, const char* condition, const std::string& message) {
  std::fprintf(stderr, "%s:%d: check failed: %s%s%s\n", file, line, condition, message.empty() ? "" : ": ",
               message.c_str());
  std::fflush(stderr);
  std::abort();
}

}  // namespace internal
}  // namespace glint

// GLINT_CHECK(store.NumVertices() == n);
// GLINT_CHECK(p >= 0 && p < NumPhotos(), "photo " << p << " of " << NumPhotos());
// A programmer error: never compiled out (unlike assert under NDEBUG).
#define GLINT_CHECK(...) GLINT_CHECK_PICK_(__VA_ARGS__, GLINT_CHECK_MSG_, GLINT_CHECK_1_, unused)(__VA_ARGS__)
#define GLINT_CHECK_PICK_(a, b, macro, ...) macro
#define GLINT_CHECK_1_(cond)                                                    \
  do {                                                                          \
    if (__builtin_expect(!(cond), 0)) ::glint::internal::CheckFailed(__FILE__, __LINE__, #cond, ""); \
  } while (false)
#define GLINT_CHECK_MSG_(cond, stream_expr)                                     \
  do {                                                                          \
    if (__builtin_expect(!(cond), 0)) {                                         \
      std::ostringstream glint_check_stream_;                                   \
      glint_check_stream_ << stream_expr;                                       \
      ::glint::internal::CheckFailed(__FILE__, __LINE__, #cond, glint_check_stream_.str()); \
    }                                                                           \
  } while (false)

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
