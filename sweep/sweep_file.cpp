// sweep.json, written by hand and read with SQLite's JSON functions.
#include "sweep/sweep_file.h"

#include <cstdint>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <utility>
#include <vector>

#include "core/json.h"
#include "store/sqlite.h"

namespace tp::sweep {
namespace {

namespace fs = std::filesystem;
using store::SqlValue;

constexpr int kFormat = 1;

void append_string_array(std::string& out, const std::vector<std::string>& v) {
  out += '[';
  for (size_t i = 0; i < v.size(); ++i) {
    if (i) out += ", ";
    append_json_string(out, v[i]);
  }
  out += ']';
}

// sweep.json is read with SQLite's JSON functions on an in-memory database: the store already
// links a complete JSON parser.
class JsonDoc {
 public:
  JsonDoc(std::string text, std::string origin)
      : db_(":memory:"), text_(std::move(text)), origin_(std::move(origin)) {
    auto st = db_.prepare("SELECT json_valid(?1)");
    st.bind(1, text_);
    st.step();
    if (st.integer(0) != 1) throw SweepError(origin_ + " is not valid JSON");
  }
  std::string string(const std::string& path) const {
    SqlValue v = extract(path);
    if (v.index() != 3) throw SweepError(origin_ + ": '" + path + "' must be a string");
    return std::get<std::string>(v);
  }
  int64_t integer(const std::string& path) const {
    SqlValue v = extract(path);
    if (v.index() != 1) throw SweepError(origin_ + ": '" + path + "' must be an integer");
    return std::get<int64_t>(v);
  }
  // Each element of the array (or member of the object) at `path` as (key, value text); strings
  // come unquoted, anything else as JSON text.
  std::vector<std::pair<std::string, std::string>> each(const std::string& path) const {
    auto st = db_.prepare("SELECT key, value, type FROM json_each(?1, ?2)");
    st.bind(1, text_).bind(2, path);
    std::vector<std::pair<std::string, std::string>> out;
    while (st.step()) out.emplace_back(st.text(0), st.text(1));
    return out;
  }
  std::vector<std::string> strings(const std::string& path) const {
    auto st = db_.prepare("SELECT value, type FROM json_each(?1, ?2)");
    st.bind(1, text_).bind(2, path);
    std::vector<std::string> out;
    while (st.step()) {
      if (st.text(1) != "text") throw SweepError(origin_ + ": '" + path + "' must hold strings");
      out.push_back(st.text(0));
    }
    return out;
  }

 private:
  SqlValue extract(const std::string& path) const {
    auto st = db_.prepare("SELECT json_extract(?1, ?2)");
    st.bind(1, text_).bind(2, path);
    st.step();
    SqlValue v = st.value(0);
    if (v.index() == 0) throw SweepError(origin_ + ": missing '" + path + "'");
    return v;
  }

  mutable store::Database db_;
  std::string text_;
  std::string origin_;
};

}  // namespace

bool sweep_json_exists(const std::string& dir) {
  return fs::exists(fs::path(dir) / "sweep.json");
}

void write_sweep_json(const Sweep& s) {
  std::string j = "{\n  \"format\": " + std::to_string(kFormat) + ",\n  \"script\": ";
  append_json_string(j, s.script);
  j += ",\n  \"args\": ";
  append_string_array(j, s.args);
  j += ",\n  \"over\": [";
  for (size_t i = 0; i < s.over.size(); ++i) {
    j += i ? ", " : "";
    j += "{\"key\": ";
    append_json_string(j, s.over[i].key);
    j += ", \"values\": ";
    append_string_array(j, s.over[i].values);
    j += "}";
  }
  j += "],\n  \"cwd\": ";
  append_json_string(j, s.cwd);
  j += ",\n  \"tasks\": [\n";
  for (size_t i = 0; i < s.tasks.size(); ++i) {
    const Task& t = s.tasks[i];
    j += "    {\"index\": " + std::to_string(t.index) + ", \"values\": {";
    for (size_t k = 0; k < t.values.size(); ++k) {
      j += k ? ", " : "";
      append_json_string(j, t.values[k].first);
      j += ": ";
      append_json_string(j, t.values[k].second);
    }
    j += "}, \"script\": ";
    append_json_string(j, t.script);
    j += ", \"args\": ";
    append_string_array(j, t.args);
    j += ", \"db\": ";
    append_json_string(j, t.db);
    j += ", \"log\": ";
    append_json_string(j, t.log);
    j += i + 1 < s.tasks.size() ? "},\n" : "}\n";
  }
  j += "  ],\n  \"slurm_jobs\": ";
  append_string_array(j, s.slurm_jobs);
  j += "\n}\n";
  // Written beside and renamed over, so a reader never sees half a file.
  const std::string path = s.path("sweep.json"), tmp = path + ".tmp";
  {
    std::ofstream out(tmp, std::ios::trunc);
    out << j;
    if (!out.flush()) throw SweepError("cannot write " + tmp);
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) throw SweepError("cannot write " + path + ": " + ec.message());
}

Sweep read_sweep_json(const std::string& dir) {
  const std::string path = (fs::path(dir) / "sweep.json").string();
  std::ifstream in(path);
  if (!in) throw SweepError("no sweep in " + dir + " (" + path + " cannot be read)");
  std::stringstream ss;
  ss << in.rdbuf();
  const JsonDoc doc(ss.str(), path);
  if (doc.integer("$.format") != kFormat) {
    throw SweepError(path + " has format " + std::to_string(doc.integer("$.format")) +
                     "; this taskphase reads format " + std::to_string(kFormat));
  }
  Sweep s;
  s.dir = dir;
  s.script = doc.string("$.script");
  s.args = doc.strings("$.args");
  s.cwd = doc.string("$.cwd");
  s.slurm_jobs = doc.strings("$.slurm_jobs");
  const auto over = doc.each("$.over");
  for (size_t i = 0; i < over.size(); ++i) {
    const std::string p = "$.over[" + std::to_string(i) + "]";
    s.over.push_back({doc.string(p + ".key"), doc.strings(p + ".values")});
  }
  const auto tasks = doc.each("$.tasks");
  for (size_t i = 0; i < tasks.size(); ++i) {
    const std::string p = "$.tasks[" + std::to_string(i) + "]";
    Task t;
    t.index = static_cast<int>(doc.integer(p + ".index"));
    if (t.index != static_cast<int>(i)) throw SweepError(path + ": task " + p + " is out of order");
    for (const auto& [k, v] : doc.each(p + ".values")) t.values.emplace_back(k, v);
    t.script = doc.string(p + ".script");
    t.args = doc.strings(p + ".args");
    t.db = doc.string(p + ".db");
    t.log = doc.string(p + ".log");
    // The file names come from the file: keep them inside the sweep directory.
    for (const std::string* f : {&t.db, &t.log}) {
      if (f->empty() || f->find('/') != std::string::npos || *f == "." || *f == "..") {
        throw SweepError(path + ": task " + std::to_string(i) + " has a bad file name '" + *f +
                         "'");
      }
    }
    s.tasks.push_back(std::move(t));
  }
  return s;
}

}  // namespace tp::sweep
