#pragma once
// How the tests check a refusal of arguments: an std::invalid_argument with an exact message.

#include <gtest/gtest.h>

#include <functional>
#include <stdexcept>
#include <string>

namespace formation::test_support {

/// Expects `action` to throw std::invalid_argument whose message is exactly `message`.
inline void expect_invalid_argument(const std::function<void()>& action, const std::string& message) {
  try {
    action();
    ADD_FAILURE() << "no std::invalid_argument: " << message;
  } catch (const std::invalid_argument& error) {
    EXPECT_EQ(std::string(error.what()), message);
  }
}

}  // namespace formation::test_support
