#pragma once
// Runs a node script of tests/bridge (the independent protocol peers) and returns what it printed.

#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace safeteleop::testing {

inline std::string node_script(const std::string& name) {
  return std::string(SAFETELEOP_SOURCE_DIR) + "/tests/bridge/" + name;
}

/// `node SCRIPT --deps NODE_MODULES ARGS < stdin_text`; the lines of its standard output. Fails the test when
/// node is missing or exits non-zero.
inline std::vector<std::string> run_node(const std::string& script, const std::string& args,
                                         const std::string& stdin_text = {}) {
  std::vector<std::string> lines;
  const std::string node = SAFETELEOP_NODE;
  if (node.empty()) {
    ADD_FAILURE() << "node was not found at configure time (scripts/web-deps.sh installs it)";
    return lines;
  }
  const auto input = std::filesystem::temp_directory_path() /
                     ("safeteleop_node_" + std::to_string(::testing::UnitTest::GetInstance()->random_seed()) +
                      "_" + std::to_string(reinterpret_cast<std::uintptr_t>(&lines)) + ".txt");
  std::ofstream(input) << stdin_text;
  const std::string command = node + " " + node_script(script) + " --deps " + SAFETELEOP_NODE_MODULES + " " +
                              args + " < " + input.string();
  FILE* pipe = ::popen(command.c_str(), "r");
  if (pipe == nullptr) {
    ADD_FAILURE() << "cannot run " << command;
    return lines;
  }
  std::string line;
  char buffer[4096];
  while (std::fgets(buffer, sizeof(buffer), pipe) != nullptr) {
    line += buffer;
    if (!line.empty() && line.back() == '\n') {
      line.pop_back();
      lines.push_back(line);
      line.clear();
    }
  }
  if (!line.empty()) lines.push_back(line);
  const int status = ::pclose(pipe);
  std::filesystem::remove(input);
  EXPECT_EQ(status, 0) << command;
  return lines;
}

}  // namespace safeteleop::testing
