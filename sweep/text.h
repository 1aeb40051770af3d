// Small string helpers the sweep files share: splitting, trimming, quoting and task file names.
#pragma once

#include <algorithm>
#include <cstddef>
#include <filesystem>
#include <string>
#include <vector>

namespace tp::sweep::text {

inline std::vector<std::string> split(const std::string& s, char sep) {
  std::vector<std::string> out;
  std::string cur;
  for (char c : s) {
    if (c == sep) {
      out.push_back(cur);
      cur.clear();
    } else {
      cur += c;
    }
  }
  out.push_back(cur);
  return out;
}

inline std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  return s.substr(b);
}

inline std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

inline std::string absolute(const std::string& p) {
  return std::filesystem::absolute(p).lexically_normal().string();
}

inline std::string padded(int i, int width) {
  std::string s = std::to_string(i);
  while (static_cast<int>(s.size()) < width) s = "0" + s;
  return s;
}

// Digits of the task numbers in file names (at least 3, so task-007.db sorts as expected).
inline int index_width(size_t tasks) {
  int w = 1;
  for (size_t n = tasks > 0 ? tasks - 1 : 0; n >= 10; n /= 10) ++w;
  return std::max(3, w);
}

}  // namespace tp::sweep::text
