// A task's state from its database (read only, from any host), its launch, the merge of all.
#include "sweep/task_state.h"

#include <cstdio>
#include <filesystem>

#include "store/merge.h"
#include "store/results_store.h"
#include "store/sqlite.h"
#include "sweep/text.h"

namespace tp::sweep {

namespace fs = std::filesystem;
using text::absolute;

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

}  // namespace tp::sweep
