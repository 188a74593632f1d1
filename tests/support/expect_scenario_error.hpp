#pragma once
// How the tests check a refused scenario file: the message starts "file:line: key: ", the error's line
// and key agree with it, and it mentions what the case expects.

#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "formation/io/scenario_file.hpp"

namespace formation::test_support {

inline void expect_scenario_error(const std::string& text, const std::string& source, int line, const std::string& key,
                                  const std::vector<std::string>& mentions = {}) {
  try {
    static_cast<void>(io::parse_scenario(text, source));
    ADD_FAILURE() << "accepted:\n" << text;
  } catch (const io::ScenarioError& error) {
    const std::string what = error.what();
    const std::string head = source + ":" + std::to_string(line) + ": " + key + ": ";
    EXPECT_EQ(what.rfind(head, 0), 0U) << "message: " << what << "\nexpected to start with: " << head;
    EXPECT_EQ(error.line(), line) << what;
    EXPECT_EQ(error.key(), key) << what;
    for (const std::string& part : mentions) {
      EXPECT_NE(what.find(part), std::string::npos) << "message: " << what << "\nexpected to mention: " << part;
    }
  }
}

}  // namespace formation::test_support
