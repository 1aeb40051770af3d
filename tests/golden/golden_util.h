// Golden-output comparison: a program's text against tests/golden/<case>.txt, or rewriting it.
#pragma once

#include <gtest/gtest.h>

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <string>
#include <vector>

#include "tests/shell/run_process.h"

namespace tp::test {

inline std::string golden_path(const std::string& name) {
  return std::string(TP_SOURCE_DIR) + "/tests/golden/" + name + ".txt";
}

inline std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

// With TP_GOLDEN_WRITE=1 in the environment the file is (re)written instead of compared: the one
// way to regenerate a golden file, and only after proving the difference is intended.
inline void expect_golden(const std::string& name, const std::string& text) {
  const std::string path = golden_path(name);
  const char* write = std::getenv("TP_GOLDEN_WRITE");
  if (write && std::string(write) == "1") {
    std::ofstream(path, std::ios::binary | std::ios::trunc) << text;
    GTEST_SKIP() << "wrote " << path;
  }
  const auto want = split_lines(read_file(path));
  const auto got = split_lines(text);
  ASSERT_FALSE(want.empty()) << path << " is missing or empty";
  // The first difference says which value moved; the rest would only repeat the consequence.
  for (size_t k = 0; k < std::max(want.size(), got.size()); ++k) {
    const std::string w = k < want.size() ? want[k] : "(end of golden file)";
    const std::string g = k < got.size() ? got[k] : "(end of output)";
    ASSERT_EQ(w, g) << name << " line " << k + 1 << " differs";
  }
}

// Runs `taskphase run tests/golden/golden.lua case=<name>` and returns its stdout.
inline std::string run_golden_case(const std::string& name) {
  TempDir dir;
  const auto r = run_taskphase(
      dir, {"run", std::string(TP_SOURCE_DIR) + "/tests/golden/golden.lua", "case=" + name});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  return r.out;
}

}  // namespace tp::test
