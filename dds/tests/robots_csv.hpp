#pragma once
// robots.csv as the DDS tests read it: each robot's rows in time order, each row its fields by column name.
#include <gtest/gtest.h>

#include <cstddef>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace formation::dds::test {

using CsvRow = std::map<std::string, std::string>;

inline std::map<std::string, std::vector<CsvRow>> read_robots_csv(const std::filesystem::path& file) {
  std::map<std::string, std::vector<CsvRow>> rows;
  std::ifstream in(file);
  EXPECT_TRUE(in.good()) << file;
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  while (std::getline(in, line)) {
    std::stringstream fields(line);
    CsvRow row;
    std::size_t i = 0;
    for (std::string field; std::getline(fields, field, ',') && i < names.size(); ++i) row[names[i]] = field;
    rows[row["robot"]].push_back(row);
  }
  return rows;
}

}  // namespace formation::dds::test
