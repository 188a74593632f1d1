#pragma once
// How the tests check a configuration error: a ParameterError on the right key, saying the value and the limit.

#include <gtest/gtest.h>

#include <functional>
#include <string>

#include "formation/core/validation.hpp"

namespace formation::test_support {

/// Expects `action` to throw ParameterError on `field` whose message names the field, `value` and `limit`.
inline void expect_parameter_error(const std::function<void()>& action, const std::string& field,
                                   const std::string& value, const std::string& limit) {
  try {
    action();
    ADD_FAILURE() << "no ParameterError for " << field;
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), field);
    const std::string message = error.what();
    EXPECT_NE(message.find(field), std::string::npos) << message;
    EXPECT_NE(message.find(value), std::string::npos) << message;
    EXPECT_NE(message.find(limit), std::string::npos) << message;
  }
}

/// Expects `action` to throw ParameterError on `field` whose message says `what`.
inline void expect_parameter_refusal(const std::function<void()>& action, const std::string& field,
                                     const std::string& what) {
  expect_parameter_error(action, field, what, what);
}

/// Expects `action` to throw ParameterError on `field` with exactly the message "field: message".
inline void expect_parameter_message(const std::function<void()>& action, const std::string& field,
                                     const std::string& message) {
  try {
    action();
    ADD_FAILURE() << "no ParameterError for " << field;
  } catch (const ParameterError& error) {
    EXPECT_EQ(error.field(), field);
    EXPECT_EQ(std::string(error.what()), field + ": " + message);
  }
}

}  // namespace formation::test_support
