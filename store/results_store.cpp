// Implementation of the results store: schema application, run lifecycle, per-iteration logging.
#include "store/results_store.h"

#include <signal.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <fstream>
#include <sstream>

#include "core/sealed.h"
#include "store/schema_sql.h"

namespace tp::store {
namespace {

// Bumped when the schema changes incompatibly; a newer database is refused rather than misread.
constexpr int kSchemaVersion = 1;

SqlValue optional_value(const std::optional<int64_t>& v) {
  return v ? SqlValue{*v} : SqlValue{};
}
SqlValue optional_value(const std::optional<double>& v) {
  return v && !std::isnan(*v) ? SqlValue{*v} : SqlValue{};
}

// What /proc/PID/stat says of a process: its state letter (R, S, Z, ...) and its start time in
// clock ticks since boot. state is 0 when the file cannot be read (no such process, no /proc).
struct ProcStat {
  char state = 0;
  int64_t start = 0;
};

ProcStat read_proc_stat(int64_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  if (!std::getline(f, line)) return {};
  // Field 2 (comm) may contain spaces and parentheses: fields resume after the last ')'.
  const auto close = line.rfind(')');
  if (close == std::string::npos || close + 2 >= line.size()) return {};
  std::istringstream rest(line.substr(close + 2));
  ProcStat out;
  std::string field;
  // After ')' come fields 3..: the state is field 3, starttime field 22.
  for (int i = 3; i <= 22 && (rest >> field); ++i) {
    if (i == 3) out.state = field.empty() ? 0 : field[0];
    if (i == 22) {
      try {
        out.start = std::stoll(field);
      } catch (const std::exception&) {
        out.start = 0;
      }
    }
  }
  return out;
}

}  // namespace

std::string host_name() {
  char buf[256] = {0};
  if (gethostname(buf, sizeof buf - 1) != 0) return "unknown";
  return buf;
}

ProcessId process_id(int64_t pid) {
  return {pid, read_proc_stat(pid).start};
}

ProcessId this_process() {
  return process_id(static_cast<int64_t>(getpid()));
}

bool process_alive(const ProcessId& p) {
  if (p.pid <= 0) return false;
  if (kill(static_cast<pid_t>(p.pid), 0) != 0 && errno == ESRCH) return false;
  // The pid exists (or belongs to another user: EPERM). kill() succeeds on a zombie, which holds
  // its pid until its parent reaps it: a writer killed with SIGKILL stays one for as long as the
  // parent (a shell, a test driver) has not called wait(), and it will never write again.
  const ProcStat now = read_proc_stat(p.pid);
  if (now.state == 'Z' || now.state == 'X') return false;
  // A different start time means the pid was reused by an unrelated process.
  if (p.start != 0 && now.start != 0 && now.start != p.start) return false;
  return true;
}

int schema_version() {
  return kSchemaVersion;
}

void apply_schema(Database& db) {
  auto v = db.prepare("PRAGMA user_version");
  v.step();
  const int64_t version = v.integer(0);
  v.reset();
  if (version > kSchemaVersion) {
    throw SqlError("database '" + db.path() + "' has schema version " + std::to_string(version) +
                   " but this taskphase knows only up to " + std::to_string(kSchemaVersion));
  }
  db.exec(kSchemaSql);
  db.exec("PRAGMA user_version = " + std::to_string(kSchemaVersion));
}

ResultsStore::ResultsStore(const std::string& path) : db_(path) {
  {
    Transaction t(db_);
    apply_schema(db_);
    t.commit();
  }
  insert_metric_.emplace(
      db_.prepare("INSERT INTO metrics(run, iter, env_steps, wall_s, key, value) VALUES (?1, ?2, "
                  "?3, ?4, ?5, ?6) "
                  "ON CONFLICT(run, iter, key) DO UPDATE SET env_steps = excluded.env_steps, "
                  "wall_s = excluded.wall_s, value = excluded.value"));
  update_phase_end_.emplace(
      db_.prepare("UPDATE phases SET last_iter = max(coalesce(last_iter, ?2), ?2) "
                  "WHERE run = ?1 AND first_iter <= ?2 AND idx = (SELECT max(idx) FROM phases "
                  "WHERE run = ?1)"));
  insert_episode_.emplace(
      db_.prepare("INSERT INTO episodes(run, iter, instance, ret, length, score, success, info) "
                  "VALUES (?1, ?2, ?3, ?4, ?5, ?6, ?7, json(?8))"));
  recovered_ = recover_abandoned_runs();
}

int ResultsStore::recover_abandoned_runs() {
  Transaction t(db_);
  auto q =
      db_.prepare("SELECT id, pid, pid_start FROM runs WHERE status = 'running' AND host = ?1");
  q.bind(1, host_name());
  std::vector<std::pair<int64_t, int64_t>> dead;
  while (q.step()) {
    const ProcessId p{q.integer(1), q.integer(2)};
    if (!process_alive(p)) dead.emplace_back(q.integer(0), p.pid);
  }
  q.reset();
  auto mark = db_.prepare(
      "UPDATE runs SET status = 'interrupted', error = ?2, "
      "ended_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') WHERE id = ?1");
  for (const auto& [id, pid] : dead) {
    mark.bind(1, id).bind(2, "writer process " + std::to_string(pid) + " on " + host_name() +
                                 " ended without closing the run");
    mark.run();
  }
  t.commit();
  return static_cast<int>(dead.size());
}

int64_t ResultsStore::new_run(const RunInfo& info) {
  if (info.name.empty()) throw SqlError("a run needs a non-empty name");
  Transaction t(db_);
  SqlValue experiment;
  if (!info.experiment.empty()) {
    auto ins =
        db_.prepare("INSERT INTO experiments(name) VALUES (?1) ON CONFLICT(name) DO NOTHING");
    ins.bind(1, info.experiment).run();
    auto sel = db_.prepare("SELECT id FROM experiments WHERE name = ?1");
    sel.bind(1, info.experiment);
    sel.step();
    experiment = sel.integer(0);
    sel.reset();
  }
  const ProcessId me = this_process();
  auto st = db_.prepare(
      "INSERT INTO runs(experiment, name, domain, algorithm, seed, config, code_version, host, "
      "pid, pid_start) VALUES (?1, ?2, ?3, ?4, ?5, json(?6), ?7, ?8, ?9, ?10)");
  st.bind(1, experiment)
      .bind(2, info.name)
      .bind(3, info.domain)
      .bind(4, info.algorithm)
      .bind(5, info.seed)
      .bind(6, info.config_json)
      .bind(7, code_version())
      .bind(8, host_name())
      .bind(9, me.pid)
      .bind(10, me.start);
  st.run();
  const int64_t id = db_.last_insert_id();
  t.commit();
  return id;
}

void ResultsStore::require_run(int64_t run) {
  auto q = db_.prepare("SELECT 1 FROM runs WHERE id = ?1");
  q.bind(1, run);
  const bool found = q.step();
  q.reset();
  if (!found) throw SqlError("no run with id " + std::to_string(run) + " in " + db_.path());
}

void ResultsStore::resume(int64_t run) {
  Transaction t(db_);
  auto q = db_.prepare("SELECT status, host, pid, pid_start FROM runs WHERE id = ?1");
  q.bind(1, run);
  if (!q.step()) throw SqlError("no run with id " + std::to_string(run) + " in " + db_.path());
  const std::string status = q.text(0), host = q.text(1);
  const ProcessId owner{q.integer(2), q.integer(3)};
  q.reset();
  const ProcessId me = this_process();
  if (status == "running" && !(owner.pid == me.pid && owner.start == me.start)) {
    if (host != host_name() || process_alive(owner)) {
      throw SqlError("run " + std::to_string(run) + " is still being written by process " +
                     std::to_string(owner.pid) + " on " + host);
    }
  }
  auto up = db_.prepare(
      "UPDATE runs SET status = 'running', error = NULL, ended_at = NULL, host = ?2, pid = ?3, "
      "pid_start = ?4 WHERE id = ?1");
  up.bind(1, run).bind(2, host_name()).bind(3, me.pid).bind(4, me.start);
  up.run();
  t.commit();
}

void ResultsStore::insert_episodes(int64_t run, int64_t iter, const std::vector<Episode>& eps) {
  auto& st = *insert_episode_;
  for (const Episode& e : eps) {
    if (!std::isfinite(e.ret)) throw SqlError("episode return must be finite");
    st.bind(1, run).bind(2, iter).bind(3, optional_value(e.instance)).bind(4, e.ret);
    st.bind(5, e.length).bind(6, optional_value(e.score));
    st.bind(7, e.success ? SqlValue{int64_t{*e.success ? 1 : 0}} : SqlValue{});
    st.bind(8, e.info_json);
    st.run();
  }
}

void ResultsStore::log(int64_t run, int64_t iter,
                       const std::vector<std::pair<std::string, double>>& metrics,
                       const IterationStats& stats, const std::vector<Episode>& episodes) {
  Transaction t(db_);
  require_run(run);
  auto& st = *insert_metric_;
  for (const auto& [key, value] : metrics) {
    st.bind(1, run).bind(2, iter).bind(3, optional_value(stats.env_steps));
    st.bind(4, optional_value(stats.wall_s)).bind(5, key);
    st.bind(6, std::isnan(value) ? SqlValue{} : SqlValue{value});
    st.run();
  }
  insert_episodes(run, iter, episodes);
  update_phase_end_->bind(1, run).bind(2, iter);
  update_phase_end_->run();
  t.commit();
}

void ResultsStore::episodes(int64_t run, int64_t iter, const std::vector<Episode>& eps) {
  Transaction t(db_);
  require_run(run);
  insert_episodes(run, iter, eps);
  t.commit();
}

int64_t ResultsStore::next_iter(int64_t run) {
  auto q = db_.prepare(
      "SELECT max(coalesce((SELECT max(iter) FROM metrics WHERE run = ?1), -1), "
      "coalesce((SELECT max(iter) FROM episodes WHERE run = ?1), -1)) + 1");
  q.bind(1, run);
  q.step();
  const int64_t n = q.integer(0);
  q.reset();
  return n;
}

int64_t ResultsStore::phase(int64_t run, double beta, int64_t first_iter) {
  if (!std::isfinite(beta)) throw SqlError("phase beta must be a finite number");
  Transaction t(db_);
  require_run(run);
  auto q = db_.prepare("SELECT coalesce(max(idx), -1), max(first_iter) FROM phases WHERE run = ?1");
  q.bind(1, run);
  q.step();
  const int64_t idx = q.integer(0) + 1;
  const bool has_prev = !q.is_null(1);
  const int64_t prev_first = q.integer(1);
  q.reset();
  if (has_prev && first_iter < prev_first) {
    throw SqlError("phase starting at iteration " + std::to_string(first_iter) +
                   " is before the previous phase's start (" + std::to_string(prev_first) + ")");
  }
  auto ins = db_.prepare("INSERT INTO phases(run, idx, beta, first_iter) VALUES (?1, ?2, ?3, ?4)");
  ins.bind(1, run).bind(2, idx).bind(3, beta).bind(4, first_iter);
  ins.run();
  t.commit();
  return idx;
}

void ResultsStore::rewind(int64_t run, int64_t iter) {
  Transaction t(db_);
  require_run(run);
  for (const char* sql : {"DELETE FROM metrics WHERE run = ?1 AND iter > ?2",
                          "DELETE FROM episodes WHERE run = ?1 AND iter > ?2",
                          // The phase starting at iter + 1 was recorded before the checkpoint.
                          "DELETE FROM phases WHERE run = ?1 AND first_iter > ?2 + 1",
                          "UPDATE phases SET last_iter = ?2 WHERE run = ?1 AND last_iter > ?2"}) {
    auto st = db_.prepare(sql);
    st.bind(1, run).bind(2, iter);
    st.run();
  }
  t.commit();
}

void ResultsStore::checkpoint(int64_t run, int64_t iter, const std::string& blob,
                              bool replace_older) {
  Transaction t(db_);
  require_run(run);
  auto st = db_.prepare(
      "INSERT INTO checkpoints(run, iter, blob) VALUES (?1, ?2, ?3) ON CONFLICT(run, iter) DO "
      "UPDATE SET blob = excluded.blob, created_at = excluded.created_at");
  // Stored in the checksummed envelope, so a damaged blob is refused before it is decoded.
  const auto sealed = seal(blob.data(), blob.size());
  st.bind(1, run).bind(2, iter).bind(3, SqlValue{Blob{std::string(sealed.begin(), sealed.end())}});
  st.run();
  if (replace_older) {
    auto del = db_.prepare("DELETE FROM checkpoints WHERE run = ?1 AND iter < ?2");
    del.bind(1, run).bind(2, iter);
    del.run();
  }
  t.commit();
}

std::optional<Checkpoint> ResultsStore::latest_checkpoint(int64_t run,
                                                          std::optional<int64_t> at_or_before) {
  auto q = db_.prepare(
      "SELECT iter, blob FROM checkpoints WHERE run = ?1 AND (?2 IS NULL OR iter <= ?2) "
      "ORDER BY iter DESC LIMIT 1");
  q.bind(1, run).bind(2, at_or_before ? SqlValue{*at_or_before} : SqlValue{});
  if (!q.step()) return std::nullopt;
  const int64_t iter = q.integer(0);
  const SqlValue v = q.value(1);
  q.reset();
  const std::string what =
      "the checkpoint of run " + std::to_string(run) + " at iteration " + std::to_string(iter);
  // A blob turned into text (by an UPDATE with || in SQL, say) holds the same bytes.
  const std::string* b = std::holds_alternative<Blob>(v)          ? &std::get<Blob>(v).bytes
                         : std::holds_alternative<std::string>(v) ? &std::get<std::string>(v)
                                                                  : nullptr;
  if (!b) throw std::runtime_error(what + " is not a blob (damaged database?)");
  const std::string& stored = *b;
  // Blobs written before the envelope existed pass through unchanged.
  const Unsealed u = unseal(stored.data(), stored.size(), what);
  return Checkpoint{iter, std::string(reinterpret_cast<const char*>(u.data), u.size)};
}

void ResultsStore::end_run(int64_t run, const std::string& status, const std::string& error) {
  if (status != "finished" && status != "failed" && status != "interrupted") {
    throw SqlError("a run ends as finished, failed or interrupted (got '" + status + "')");
  }
  Transaction t(db_);
  require_run(run);
  auto st = db_.prepare(
      "UPDATE runs SET status = ?2, error = ?3, ended_at = strftime('%Y-%m-%dT%H:%M:%fZ', 'now') "
      "WHERE id = ?1");
  st.bind(1, run).bind(2, status).bind(3, error.empty() ? SqlValue{} : SqlValue{error});
  st.run();
  t.commit();
}

std::string ResultsStore::status(int64_t run) {
  auto q = db_.prepare("SELECT status FROM runs WHERE id = ?1");
  q.bind(1, run);
  if (!q.step()) throw SqlError("no run with id " + std::to_string(run) + " in " + db_.path());
  std::string s = q.text(0);
  q.reset();
  return s;
}

}  // namespace tp::store
