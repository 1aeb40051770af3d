// Sweeps: grid expansion, sweep.json, task states from their databases, the local and Slurm back
// ends.
#include "shell/sweep.h"

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <sys/select.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>
#include <tuple>

#include "core/json.h"
#include "store/merge.h"
#include "store/results_store.h"
#include "store/sqlite.h"

extern char** environ;

namespace tp::shell::sweep {
namespace {

namespace fs = std::filesystem;
using store::SqlValue;

constexpr int kFormat = 1;

std::vector<std::string> split(const std::string& s, char sep) {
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

std::string shell_quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}

std::string absolute(const std::string& p) {
  return fs::absolute(p).lexically_normal().string();
}

std::string padded(int i, int width) {
  std::string s = std::to_string(i);
  while (static_cast<int>(s.size()) < width) s = "0" + s;
  return s;
}

int index_width(size_t tasks) {
  int w = 1;
  for (size_t n = tasks > 0 ? tasks - 1 : 0; n >= 10; n /= 10) ++w;
  return std::max(3, w);
}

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

// Runs a program and returns its exit status (-1 if it could not start) and standard output.
std::pair<int, std::string> capture(const std::vector<std::string>& argv, std::string* err_out) {
  int out_pipe[2], err_pipe[2];
  if (pipe(out_pipe) != 0) return {-1, ""};
  if (pipe(err_pipe) != 0) {
    close(out_pipe[0]);
    close(out_pipe[1]);
    return {-1, ""};
  }
  posix_spawn_file_actions_t fa;
  posix_spawn_file_actions_init(&fa);
  posix_spawn_file_actions_adddup2(&fa, out_pipe[1], 1);
  posix_spawn_file_actions_adddup2(&fa, err_pipe[1], 2);
  posix_spawn_file_actions_addclose(&fa, out_pipe[0]);
  posix_spawn_file_actions_addclose(&fa, err_pipe[0]);
  std::vector<std::string> copy = argv;
  std::vector<char*> args;
  for (auto& a : copy) args.push_back(a.data());
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = posix_spawnp(&pid, args[0], &fa, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&fa);
  close(out_pipe[1]);
  close(err_pipe[1]);
  std::string out, err;
  if (rc == 0) {
    // Both pipes are drained together so a chatty stderr cannot block the child.
    char buf[4096];
    bool out_open = true, err_open = true;
    while (out_open || err_open) {
      fd_set set;
      FD_ZERO(&set);
      if (out_open) FD_SET(out_pipe[0], &set);
      if (err_open) FD_SET(err_pipe[0], &set);
      if (select(std::max(out_pipe[0], err_pipe[0]) + 1, &set, nullptr, nullptr, nullptr) < 0) {
        if (errno == EINTR) continue;
        break;
      }
      for (auto [fd, open, text] :
           {std::tuple{out_pipe[0], &out_open, &out}, std::tuple{err_pipe[0], &err_open, &err}}) {
        if (!*open || !FD_ISSET(fd, &set)) continue;
        const ssize_t n = read(fd, buf, sizeof buf);
        if (n <= 0) {
          *open = false;
        } else {
          text->append(buf, static_cast<size_t>(n));
        }
      }
    }
  }
  close(out_pipe[0]);
  close(err_pipe[0]);
  if (err_out) *err_out = err;
  if (rc != 0) {
    if (err_out) *err_out = std::strerror(rc);
    return {-1, ""};
  }
  int status = 0;
  while (waitpid(pid, &status, 0) < 0 && errno == EINTR) {
  }
  return {WIFEXITED(status) ? WEXITSTATUS(status) : -1, out};
}

std::string trim(std::string s) {
  while (!s.empty() && (s.back() == '\n' || s.back() == '\r' || s.back() == ' ')) s.pop_back();
  size_t b = 0;
  while (b < s.size() && s[b] == ' ') ++b;
  return s.substr(b);
}

std::string last_line(const std::string& path) {
  std::ifstream in(path);
  std::string line, last;
  while (std::getline(in, line)) {
    if (!trim(line).empty()) last = line;
  }
  return trim(last);
}

volatile sig_atomic_t g_stop = 0;
void on_stop_signal(int sig) {
  g_stop = sig;
}

// An exclusive lock on the sweep directory for the lifetime of the object: two local back ends
// must not start the same task twice.
class DirLock {
 public:
  explicit DirLock(const std::string& path) {
    fd_ = open(path.c_str(), O_CREAT | O_RDWR | O_CLOEXEC, 0644);
    if (fd_ < 0) throw SweepError("cannot create " + path + ": " + std::strerror(errno));
    if (flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      close(fd_);
      throw SweepError("another taskphase sweep is running this sweep (" + path + " is locked)");
    }
  }
  ~DirLock() { close(fd_); }
  DirLock(const DirLock&) = delete;
  DirLock& operator=(const DirLock&) = delete;

 private:
  int fd_ = -1;
};

std::string seconds(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.1f s", s);
  return buf;
}

// One line saying how a task that is no longer running stands.
std::string describe_end(const Sweep& s, const Task& t) {
  const TaskStatus st = task_status(s, t);
  switch (st.state) {
    case State::finished:
      return "finished";
    case State::failed:
      return "failed: " + st.error.substr(0, st.error.find('\n'));
    case State::interrupted:
      return "interrupted at iteration " + std::to_string(st.last_iter);
    case State::running:
      return "ended without closing its run (last iteration " + std::to_string(st.last_iter) + ")";
    case State::not_started:
      return "ended before its run began";
  }
  return "";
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

const char* state_name(State s) {
  switch (s) {
    case State::not_started:
      return "not started";
    case State::running:
      return "running";
    case State::interrupted:
      return "interrupted";
    case State::failed:
      return "failed";
    case State::finished:
      return "finished";
  }
  return "?";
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

TaskStatus task_status(const Sweep& s, const Task& t) {
  TaskStatus st;
  const std::string path = s.path(t.db);
  if (!fs::exists(path)) return st;
  try {
    store::Database db(path, /*readonly=*/true);
    auto has =
        db.prepare("SELECT count(*) FROM sqlite_master WHERE type = 'table' AND name = 'runs'");
    has.step();
    if (has.integer(0) == 0) return st;
    has.reset();
    auto q = db.prepare("SELECT id, status, coalesce(error, ''), host, pid FROM runs ORDER BY id");
    bool any_failed = false, any_interrupted = false, any_running = false;
    while (q.step()) {
      ++st.runs;
      st.run = q.integer(0);
      const std::string status = q.text(1);
      if (status == "failed") {
        any_failed = true;
        if (st.error.empty()) st.error = q.text(2);
      } else if (status == "interrupted") {
        any_interrupted = true;
      } else if (status == "running") {
        any_running = true;
        st.host = q.text(3);
        st.pid = q.integer(4);
      }
    }
    if (st.runs == 0) return st;
    st.state = any_failed        ? State::failed
               : any_interrupted ? State::interrupted
               : any_running     ? State::running
                                 : State::finished;
    auto c = db.prepare("SELECT max(iter) FROM checkpoints WHERE run = ?1");
    c.bind(1, st.run);
    c.step();
    if (!c.is_null(0)) st.checkpoint = c.integer(0);
    c.reset();
    auto m = db.prepare("SELECT coalesce(max(iter), -1) FROM metrics WHERE run = ?1");
    m.bind(1, st.run);
    m.step();
    st.last_iter = m.integer(0);
  } catch (const store::SqlError& e) {
    throw SweepError("task " + std::to_string(t.index) + ": cannot read " + path + ": " + e.what());
  }
  return st;
}

std::optional<Launch> prepare_launch(const Sweep& s, const Task& t) {
  const TaskStatus st = task_status(s, t);
  if (st.state == State::finished) return std::nullopt;
  const std::string db_path = s.path(t.db);
  if (st.state == State::running && st.host == store::host_name()) {
    const store::ProcessId owner = store::process_id(st.pid);
    if (store::process_alive(owner)) {
      throw SweepError("task " + std::to_string(t.index) + " (" + t.label() +
                       ") is being run by process " + std::to_string(st.pid));
    }
  }
  Launch l;
  l.args = {t.script};
  l.args.insert(l.args.end(), t.args.begin(), t.args.end());
  l.args.push_back("db=" + absolute(db_path));
  if (st.runs == 1 && st.checkpoint) {
    {
      store::ResultsStore rs(db_path);
      // The previous attempt died without closing its run (killed, or its node was lost); no
      // other attempt of this task runs, so it cannot still be writing.
      if (rs.status(st.run) == "running") {
        rs.end_run(st.run, "interrupted", "its sweep task ended without closing the run");
      }
    }
    l.args.push_back("resume=" + std::to_string(st.run));
    l.how = "resuming run " + std::to_string(st.run) + " from iteration " +
            std::to_string(*st.checkpoint);
  } else {
    // Nothing to resume from: the task starts again from an empty database (what it logged is
    // replayed, the runs being deterministic).
    std::error_code ec;
    for (const char* suffix : {"", "-wal", "-shm", "-journal"}) fs::remove(db_path + suffix, ec);
    l.how = st.runs > 0 ? std::string("starting again (") + state_name(st.state) +
                              " with no checkpoint to resume from)"
                        : "new run";
  }
  return l;
}

std::string self_executable() {
  std::error_code ec;
  const auto p = fs::read_symlink("/proc/self/exe", ec);
  if (ec) throw SweepError("cannot find the taskphase executable: " + ec.message());
  return p.string();
}

int run_local(const Sweep& s, int jobs) {
  if (jobs < 1) throw SweepError("-j must be at least 1");
  DirLock lock(s.path("sweep.lock"));
  const std::string bin = self_executable();
  std::vector<int> todo;
  int finished_before = 0;
  for (const Task& t : s.tasks) {
    if (task_status(s, t).state == State::finished) {
      ++finished_before;
    } else {
      todo.push_back(t.index);
    }
  }
  const int n = static_cast<int>(s.tasks.size());
  std::printf("sweep %s: %d tasks, %d finished before, %zu to run, %d at a time\n", s.dir.c_str(),
              n, finished_before, todo.size(), jobs);
  std::fflush(stdout);

  struct sigaction sa {
  }, old_int{}, old_term{};
  sa.sa_handler = on_stop_signal;
  sigemptyset(&sa.sa_mask);
  sa.sa_flags = 0;  // no SA_RESTART: waitpid returns EINTR and the loop sees the signal
  g_stop = 0;
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);

  struct Running {
    int task;
    std::chrono::steady_clock::time_point start;
  };
  std::map<pid_t, Running> running;
  size_t next = 0;
  int done = finished_before;
  std::vector<int> failed;
  bool forwarded = false;
  while (next < todo.size() || !running.empty()) {
    while (!g_stop && next < todo.size() && static_cast<int>(running.size()) < jobs) {
      const Task& t = s.tasks[todo[next++]];
      std::optional<Launch> l;
      try {
        l = prepare_launch(s, t);
      } catch (const std::exception& e) {
        std::printf("[skip] task %d %s: %s\n", t.index, t.label().c_str(), e.what());
        failed.push_back(t.index);
        continue;
      }
      if (!l) {
        ++done;
        continue;
      }
      std::vector<std::string> argv{bin, "run"};
      argv.insert(argv.end(), l->args.begin(), l->args.end());
      const std::string log = s.path(t.log);
      const std::string header = "== taskphase sweep: task " + std::to_string(t.index) + " (" +
                                 t.label() + "), " + l->how + "\n";
      std::fflush(stdout);
      const pid_t pid = fork();
      if (pid < 0) throw SweepError(std::string("fork failed: ") + std::strerror(errno));
      if (pid == 0) {
        // Its own process group: a Ctrl-C reaches the sweep alone, which passes one SIGTERM on
        // (a second signal would kill the task without closing its run).
        setpgid(0, 0);
        sigaction(SIGINT, &old_int, nullptr);
        sigaction(SIGTERM, &old_term, nullptr);
        const int fd = open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
        if (fd >= 0) {
          dup2(fd, 1);
          dup2(fd, 2);
          close(fd);
        }
        if (write(1, header.data(), header.size()) < 0) _exit(127);
        if (chdir(s.cwd.c_str()) != 0) {
          std::fprintf(stderr, "taskphase sweep: cannot enter %s: %s\n", s.cwd.c_str(),
                       std::strerror(errno));
          _exit(127);
        }
        std::vector<char*> args;
        for (auto& a : argv) args.push_back(a.data());
        args.push_back(nullptr);
        execv(bin.c_str(), args.data());
        std::fprintf(stderr, "taskphase sweep: cannot run %s: %s\n", bin.c_str(),
                     std::strerror(errno));
        _exit(127);
      }
      running[pid] = {t.index, std::chrono::steady_clock::now()};
      std::printf("[start] task %d %s: %s\n", t.index, t.label().c_str(), l->how.c_str());
      std::fflush(stdout);
    }
    if (running.empty()) break;
    if (g_stop && !forwarded) {
      for (const auto& [pid, r] : running) kill(pid, SIGTERM);
      forwarded = true;
    }
    int status = 0;
    const pid_t pid = waitpid(-1, &status, 0);
    if (pid < 0) {
      if (errno == EINTR) continue;
      throw SweepError(std::string("waitpid failed: ") + std::strerror(errno));
    }
    const auto it = running.find(pid);
    if (it == running.end()) continue;
    const Task& t = s.tasks[it->second.task];
    const double secs =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - it->second.start).count();
    running.erase(it);
    const std::string end = describe_end(s, t);
    if (WIFEXITED(status) && WEXITSTATUS(status) == 0 && end == "finished") {
      ++done;
      std::printf("[done %d/%d] task %d %s: finished in %s\n", done, n, t.index, t.label().c_str(),
                  seconds(secs).c_str());
    } else {
      const std::string how = WIFEXITED(status)
                                  ? "exit status " + std::to_string(WEXITSTATUS(status))
                                  : "killed by signal " + std::to_string(WTERMSIG(status));
      std::string last = last_line(s.path(t.log));
      std::printf("%s task %d %s: %s after %s, %s; log %s%s%s\n", g_stop ? "[stopped]" : "[FAILED]",
                  t.index, t.label().c_str(), how.c_str(), seconds(secs).c_str(), end.c_str(),
                  s.path(t.log).c_str(), last.empty() ? "" : ": ", last.c_str());
      if (!g_stop) failed.push_back(t.index);
    }
    std::fflush(stdout);
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  if (g_stop) {
    std::printf("sweep %s interrupted: %d of %d tasks finished; run the sweep again to go on\n",
                s.dir.c_str(), done, n);
    return 130;
  }
  std::string failed_list;
  for (int i : failed) failed_list += (failed_list.empty() ? "" : ", ") + std::to_string(i);
  std::printf("sweep %s: %d of %d tasks finished", s.dir.c_str(), done, n);
  if (!failed.empty()) std::printf(", %zu failed (task %s)", failed.size(), failed_list.c_str());
  std::printf("\n");
  return done == n ? 0 : 1;
}

int exec_task(const Sweep& s, int index) {
  if (index < 0 || index >= static_cast<int>(s.tasks.size())) {
    throw SweepError("--task " + std::to_string(index) + ": the sweep has tasks 0.." +
                     std::to_string(s.tasks.size() - 1));
  }
  const Task& t = s.tasks[index];
  const auto l = prepare_launch(s, t);
  if (!l) {
    std::printf("== taskphase sweep: task %d (%s) is finished; nothing to do\n", index,
                t.label().c_str());
    return 0;
  }
  std::printf("== taskphase sweep: task %d (%s) on %s, %s\n", index, t.label().c_str(),
              store::host_name().c_str(), l->how.c_str());
  std::fflush(stdout);
  if (chdir(s.cwd.c_str()) != 0) {
    throw SweepError("cannot enter " + s.cwd + ": " + std::strerror(errno));
  }
  std::string bin = self_executable();
  std::vector<std::string> argv{bin, "run"};
  argv.insert(argv.end(), l->args.begin(), l->args.end());
  std::vector<char*> args;
  for (auto& a : argv) args.push_back(a.data());
  args.push_back(nullptr);
  execv(bin.c_str(), args.data());
  throw SweepError("cannot run " + bin + ": " + std::strerror(errno));
}

std::vector<std::pair<int, std::string>> slurm_queue(const Sweep& s, const SlurmOptions& o) {
  std::vector<std::pair<int, std::string>> out;
  if (s.slurm_jobs.empty()) return out;
  std::string err;
  // One line per array element (-r), pending ones included: array job id, element, state.
  const auto [rc, text] = capture({o.squeue, "--me", "-h", "-r", "-o", "%F|%K|%T"}, &err);
  if (rc != 0) throw SweepError(o.squeue + " failed: " + trim(err));
  const std::set<std::string> ours(s.slurm_jobs.begin(), s.slurm_jobs.end());
  std::istringstream in(text);
  std::string line;
  while (std::getline(in, line)) {
    const auto f = split(trim(line), '|');
    if (f.size() != 3 || !ours.count(f[0])) continue;
    try {
      out.emplace_back(std::stoi(f[1]), f[2]);
    } catch (const std::exception&) {
      // Not an array element (N/A): not one of ours.
    }
  }
  return out;
}

std::string slurm_script(const Sweep& s, const SlurmOptions& o, const std::vector<int>& tasks) {
  // Consecutive indices as ranges: 0-3,5,7-8.
  std::string array;
  for (size_t i = 0; i < tasks.size();) {
    size_t j = i;
    while (j + 1 < tasks.size() && tasks[j + 1] == tasks[j] + 1) ++j;
    array += (array.empty() ? "" : ",") + std::to_string(tasks[i]);
    if (j > i) array += "-" + std::to_string(tasks[j]);
    i = j + 1;
  }
  if (o.max_parallel > 0) array += "%" + std::to_string(o.max_parallel);
  const std::string dir = absolute(s.dir);
  const int width = index_width(s.tasks.size());
  std::string name = fs::path(dir).filename().string();
  std::string out = "#!/bin/sh\n";
  out += "# taskphase sweep " + dir + ": " + std::to_string(tasks.size()) + " of " +
         std::to_string(s.tasks.size()) + " tasks, one per array element.\n";
  out += "#SBATCH --job-name=" + (name.empty() ? std::string("taskphase-sweep") : name) + "\n";
  out += "#SBATCH --array=" + array + "\n";
  // Every attempt of a task appends to the task's own log.
  out += "#SBATCH --output=" + dir + "/task-%" + std::to_string(width) + "a.log\n";
  out += "#SBATCH --open-mode=append\n";
  if (o.cpus_per_task > 0)
    out += "#SBATCH --cpus-per-task=" + std::to_string(o.cpus_per_task) + "\n";
  if (!o.partition.empty()) out += "#SBATCH --partition=" + o.partition + "\n";
  if (!o.time.empty()) out += "#SBATCH --time=" + o.time + "\n";
  for (const auto& e : o.extra) out += "#SBATCH " + e + "\n";
  out += "exec " + shell_quote(self_executable()) + " sweep --task \"$SLURM_ARRAY_TASK_ID\" " +
         shell_quote(dir) + "\n";
  return out;
}

int submit_slurm(Sweep& s, const SlurmOptions& o, bool dry_run) {
  for (const auto& e : o.extra) {
    if (e.empty() || e[0] != '-' || e.find('\n') != std::string::npos) {
      throw SweepError("--sbatch '" + e + "' must be one sbatch option such as --mem=4G");
    }
  }
  std::map<int, std::string> queued;
  for (const auto& [i, state] : slurm_queue(s, o)) queued[i] = state;
  std::vector<int> todo;
  int finished = 0;
  for (const Task& t : s.tasks) {
    if (queued.count(t.index)) continue;
    if (task_status(s, t).state == State::finished) {
      ++finished;
    } else {
      todo.push_back(t.index);
    }
  }
  if (todo.empty()) {
    std::printf("sweep %s: nothing to submit (%d finished, %zu in the queue)\n", s.dir.c_str(),
                finished, queued.size());
    return 0;
  }
  const std::string script = slurm_script(s, o, todo);
  if (dry_run) {
    std::fputs(script.c_str(), stdout);
    return 0;
  }
  const std::string file = s.path("sweep.sbatch");
  {
    std::ofstream out(file, std::ios::trunc);
    out << script;
    if (!out.flush()) throw SweepError("cannot write " + file);
  }
  std::string err;
  const auto [rc, text] = capture({o.sbatch, "--parsable", file}, &err);
  if (rc != 0) {
    throw SweepError(o.sbatch + " failed" +
                     (rc > 0 ? " (exit status " + std::to_string(rc) + ")" : "") + ": " +
                     trim(err));
  }
  // --parsable prints "JOBID" or "JOBID;CLUSTER".
  const std::string job = trim(text).substr(0, trim(text).find(';'));
  if (job.empty() || job.find_first_not_of("0123456789") != std::string::npos) {
    throw SweepError(o.sbatch + " printed '" + trim(text) + "' instead of a job id");
  }
  s.slurm_jobs.push_back(job);
  write_sweep_json(s);
  std::printf(
      "sweep %s: submitted job %s, %zu tasks (%d finished, %zu already in the queue); "
      "script %s\n",
      s.dir.c_str(), job.c_str(), todo.size(), finished, queued.size(), file.c_str());
  return 0;
}

int wait_slurm(const Sweep& s, const SlurmOptions& o, double poll_s) {
  std::set<int> in_queue;
  for (const auto& [i, state] : slurm_queue(s, o)) in_queue.insert(i);
  const int n = static_cast<int>(s.tasks.size());
  for (;;) {
    std::set<int> now;
    for (const auto& [i, state] : slurm_queue(s, o)) now.insert(i);
    for (int i : in_queue) {
      if (now.count(i)) continue;
      const Task& t = s.tasks[i];
      std::printf("[left the queue] task %d %s: %s\n", i, t.label().c_str(),
                  describe_end(s, t).c_str());
    }
    std::fflush(stdout);
    in_queue = now;
    if (in_queue.empty()) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(poll_s));
  }
  int finished = 0;
  for (const Task& t : s.tasks) finished += task_status(s, t).state == State::finished;
  std::printf("sweep %s: %d of %d tasks finished\n", s.dir.c_str(), finished, n);
  return finished == n ? 0 : 1;
}

int print_status(const Sweep& s, const SlurmOptions& o) {
  std::map<int, std::string> queued;
  std::map<int, std::string> accounting;
  if (!s.slurm_jobs.empty()) {
    for (const auto& [i, state] : slurm_queue(s, o)) queued[i] = state;
    std::string jobs;
    for (const auto& j : s.slurm_jobs) jobs += (jobs.empty() ? "" : ",") + j;
    // Accounting says why an element left the queue (TIMEOUT, OUT_OF_MEMORY, NODE_FAIL); clusters
    // without it answer with an error, and the databases alone then tell the state.
    std::string err;
    const auto [rc, text] =
        capture({o.sacct, "-n", "-P", "-X", "-j", jobs, "-o", "JobID,State,ExitCode"}, &err);
    if (rc == 0) {
      std::istringstream in(text);
      std::string line;
      while (std::getline(in, line)) {
        const auto f = split(trim(line), '|');
        if (f.size() < 3) continue;
        const auto us = f[0].find('_');
        if (us == std::string::npos) continue;
        try {
          accounting[std::stoi(f[0].substr(us + 1))] = f[1] + " (exit " + f[2] + ")";
        } catch (const std::exception&) {
          // A pending range such as 12_[3-5]: still in the queue, reported by squeue.
        }
      }
    }
  }
  int finished = 0;
  std::printf("sweep %s: %zu tasks\n", s.dir.c_str(), s.tasks.size());
  for (const Task& t : s.tasks) {
    const TaskStatus st = task_status(s, t);
    std::string what = state_name(st.state);
    if (st.state == State::finished) ++finished;
    if (queued.count(t.index)) {
      what = "slurm " + queued[t.index];
    } else if (st.state == State::failed) {
      what += ": " + st.error.substr(0, st.error.find('\n'));
    } else if (st.state != State::finished && st.state != State::not_started) {
      what += ", last iteration " + std::to_string(st.last_iter);
      if (st.checkpoint) what += ", resumable from " + std::to_string(*st.checkpoint);
    }
    if (!queued.count(t.index) && st.state != State::finished && accounting.count(t.index)) {
      what += "; slurm: " + accounting[t.index];
    }
    std::printf("  %3d  %-30s %s\n", t.index, t.label().c_str(), what.c_str());
  }
  std::printf("%d of %zu finished\n", finished, s.tasks.size());
  return finished == static_cast<int>(s.tasks.size()) ? 0 : 1;
}

int merge_tasks(const Sweep& s, const std::string& out) {
  std::vector<std::string> inputs;
  for (const Task& t : s.tasks) {
    if (fs::exists(s.path(t.db))) inputs.push_back(s.path(t.db));
  }
  if (inputs.empty()) throw SweepError("nothing to merge: no task of " + s.dir + " has a database");
  const auto report = store::merge_databases(out, inputs);
  int64_t added = 0, updated = 0, unchanged = 0;
  for (const auto& r : report.inputs) {
    added += r.runs_added;
    updated += r.runs_updated;
    unchanged += r.runs_unchanged + r.runs_kept;
  }
  std::printf(
      "merged %zu task databases into %s: %lld runs added, %lld updated, %lld unchanged; "
      "%lld runs in all\n",
      inputs.size(), out.c_str(), static_cast<long long>(added), static_cast<long long>(updated),
      static_cast<long long>(unchanged), static_cast<long long>(report.runs_total));
  return 0;
}

}  // namespace tp::shell::sweep
