// The grid of a sweep: parsing --over and expanding it, with the fixed arguments, into tasks.
#include "sweep/grid.h"

#include <filesystem>
#include <set>
#include <sstream>

#include "sweep/text.h"

namespace tp::sweep {
namespace {

namespace fs = std::filesystem;
using text::absolute;
using text::index_width;
using text::padded;
using text::split;

std::string key_of(const std::string& arg) {
  const auto eq = arg.find('=');
  return eq == std::string::npos ? "" : arg.substr(0, eq);
}

bool valid_key(const std::string& k) {
  if (k.empty()) return false;
  for (char c : k) {
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.')) return false;
  }
  return true;
}

// The top-level name of a (possibly dotted) key: ppo.lr -> ppo.
std::string root_key(const std::string& k) {
  return k.substr(0, k.find('.'));
}

}  // namespace

std::string Task::label() const {
  std::string out;
  for (const auto& [k, v] : values) out += (out.empty() ? "" : " ") + k + "=" + v;
  return out;
}

std::string Sweep::path(const std::string& file) const {
  return (fs::path(dir) / file).string();
}

std::vector<Dimension> parse_over(const std::string& spec) {
  std::vector<Dimension> out;
  std::istringstream in(spec);
  std::string word;
  while (in >> word) {
    const auto eq = word.find('=');
    if (eq == std::string::npos || eq == 0) {
      throw SweepError("--over: '" + word + "' is not key=value1,value2,...");
    }
    Dimension d{word.substr(0, eq), split(word.substr(eq + 1), ',')};
    if (!valid_key(d.key)) throw SweepError("--over: '" + d.key + "' is not a valid key");
    std::set<std::string> seen;
    for (const auto& v : d.values) {
      if (v.empty()) throw SweepError("--over: " + d.key + " has an empty value in '" + word + "'");
      if (!seen.insert(v).second)
        throw SweepError("--over: " + d.key + "=" + v + " is listed twice");
    }
    out.push_back(std::move(d));
  }
  return out;
}

Sweep make_sweep(const std::string& dir, const std::string& script,
                 const std::vector<std::string>& args, const std::vector<Dimension>& over) {
  Sweep s;
  s.dir = dir;
  s.script = script;
  s.args = args;
  s.over = over;
  s.cwd = fs::current_path().string();
  std::set<std::string> fixed, swept;
  for (const auto& a : args) {
    const std::string k = key_of(a);
    if (!valid_key(k)) throw SweepError("argument '" + a + "' is not key=value");
    if (root_key(k) == "db" || root_key(k) == "resume") {
      throw SweepError("argument '" + a + "': the sweep sets " + root_key(k) + "= for each task");
    }
    if (!fixed.insert(k).second) throw SweepError("argument " + k + " is given twice");
  }
  for (const auto& d : over) {
    if (root_key(d.key) == "db" || root_key(d.key) == "resume") {
      throw SweepError("--over " + d.key + ": the sweep sets " + root_key(d.key) +
                       "= for each task");
    }
    if (fixed.count(d.key)) {
      throw SweepError(d.key + " is both a fixed argument and a dimension of --over");
    }
    if (!swept.insert(d.key).second) throw SweepError("--over names " + d.key + " twice");
  }
  // Placeholders {key} of the script path: each names a dimension, which then chooses the script
  // instead of reaching it as an argument.
  std::set<std::string> in_script;
  for (size_t p = script.find('{'); p != std::string::npos; p = script.find('{', p + 1)) {
    const auto close = script.find('}', p);
    if (close == std::string::npos) throw SweepError("script '" + script + "': unclosed '{'");
    const std::string k = script.substr(p + 1, close - p - 1);
    if (!swept.count(k)) {
      throw SweepError("script '" + script + "' names {" + k +
                       "}, which is not a dimension of --over");
    }
    in_script.insert(k);
  }
  size_t total = 1;
  for (const auto& d : over) total *= d.values.size();
  const int width = index_width(total);
  for (size_t i = 0; i < total; ++i) {
    Task t;
    t.index = static_cast<int>(i);
    // Mixed radix, the last dimension fastest (the order of nested loops written left to right).
    size_t rest = i;
    std::vector<std::pair<std::string, std::string>> point(over.size());
    for (size_t d = over.size(); d-- > 0;) {
      point[d] = {over[d].key, over[d].values[rest % over[d].values.size()]};
      rest /= over[d].values.size();
    }
    t.values = point;
    std::string path = script;
    for (const auto& [k, v] : point) {
      const std::string ph = "{" + k + "}";
      for (size_t p = path.find(ph); p != std::string::npos; p = path.find(ph, p + v.size())) {
        path.replace(p, ph.size(), v);
      }
    }
    t.script = absolute(path);
    if (!fs::is_regular_file(t.script)) {
      throw SweepError("task " + std::to_string(i) + " (" + t.label() + "): no such script " +
                       t.script);
    }
    t.args = args;
    for (const auto& [k, v] : point) {
      if (!in_script.count(k)) t.args.push_back(k + "=" + v);
    }
    t.db = "task-" + padded(t.index, width) + ".db";
    t.log = "task-" + padded(t.index, width) + ".log";
    s.tasks.push_back(std::move(t));
  }
  return s;
}

}  // namespace tp::sweep
