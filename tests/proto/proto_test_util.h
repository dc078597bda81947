#pragma once
// Shared by the proto tests: expect an InputError whose message contains every piece.
#include <gtest/gtest.h>

#include <functional>
#include <initializer_list>
#include <string>

#include "core/util/error.h"

namespace glint::proto {

inline ::testing::AssertionResult ThrowsInputError(const std::function<void()>& f,
                                                   std::initializer_list<std::string> pieces) {
  try {
    f();
  } catch (const InputError& e) {
    const std::string msg = e.what();
    for (const auto& p : pieces)
      if (msg.find(p) == std::string::npos)
        return ::testing::AssertionFailure() << "message '" << msg << "' lacks '" << p << "'";
    return ::testing::AssertionSuccess();
  } catch (const std::exception& e) {
    return ::testing::AssertionFailure() << "threw a non-InputError: " << e.what();
  }
  return ::testing::AssertionFailure() << "did not throw";
}

}  // namespace glint::proto
