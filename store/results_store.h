// The results store: runs and everything they log (metrics, phases, episodes, checkpoints) in
// SQLite.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <utility>
#include <vector>

#include "store/sqlite.h"

namespace tp::store {

// The version string recorded with every run (git describe of the built tree).
const char* code_version();
// This machine's host name, as stored in runs.host.
std::string host_name();

// The schema version this build writes (PRAGMA user_version of every database it opens).
int schema_version();
// Creates or updates the schema of `db` (idempotent) and stamps it with schema_version(); a
// database with a newer version is refused. The caller holds the transaction.
void apply_schema(Database& db);

// What a new run records about itself. config_json must be a JSON object.
struct RunInfo {
  std::string name;
  std::string domain;
  std::string algorithm;
  int64_t seed = 0;
  std::string config_json = "{}";
  std::string experiment;  // empty: no experiment
};

// Statistics of one logged iteration; unset fields are stored as NULL.
struct IterationStats {
  std::optional<int64_t> env_steps;
  std::optional<double> wall_s;
};

// One finished episode. Fields a domain does not have stay unset (NULL); any other per-episode
// field goes into info_json (a JSON object).
struct Episode {
  std::optional<int64_t> instance;
  double ret = 0;
  int64_t length = 0;
  std::optional<double> score;
  std::optional<bool> success;
  std::string info_json = "{}";
};

struct Checkpoint {
  int64_t iter;
  std::string blob;
};

// A connection to one results database. Opening creates/updates the schema and marks as
// 'interrupted' every run of this host whose writing process no longer exists. Not thread-safe:
// use one ResultsStore per thread (SQLite serialises writers across processes).
class ResultsStore {
 public:
  explicit ResultsStore(const std::string& path);
  ResultsStore(const ResultsStore&) = delete;
  ResultsStore& operator=(const ResultsStore&) = delete;

  Database& db() { return db_; }
  // How many runs this open found abandoned and marked 'interrupted'.
  int recovered_runs() const { return recovered_; }

  int64_t new_run(const RunInfo& info);
  // Takes over a run that is not being written by a live process; status becomes 'running'.
  void resume(int64_t run);

  // Logs one iteration in one transaction: every metric, the iteration stats and the episodes.
  // Logging an iteration again replaces its metric values. NaN values are stored as NULL.
  void log(int64_t run, int64_t iter, const std::vector<std::pair<std::string, double>>& metrics,
           const IterationStats& stats, const std::vector<Episode>& episodes = {});
  void episodes(int64_t run, int64_t iter, const std::vector<Episode>& episodes);
  // Starts phase idx+1 with the given beta at iteration `first_iter`; returns its index (0-based).
  int64_t phase(int64_t run, double beta, int64_t first_iter);
  // The iteration after the last logged one (0 for a fresh run).
  int64_t next_iter(int64_t run);

  // Removes what was logged after iteration `iter` (metrics, episodes, phases begun after
  // iter + 1) in one transaction: a run resumed from its checkpoint at `iter` replays those
  // iterations, and their rows must not survive beside the replayed ones.
  void rewind(int64_t run, int64_t iter);

  // Stores the run's checkpoint at `iter`; with replace_older, the run's checkpoints at earlier
  // iterations are deleted in the same transaction (an off-policy learner's checkpoint holds its
  // replay buffer, hundreds of MB: only the latest is kept, the one a resume uses).
  void checkpoint(int64_t run, int64_t iter, const std::string& blob, bool replace_older = false);
  // The run's latest checkpoint, or with at_or_before its latest at or before that iteration
  // (to start from a point inside a run); nullopt when there is none.
  std::optional<Checkpoint> latest_checkpoint(int64_t run,
                                              std::optional<int64_t> at_or_before = std::nullopt);

  // Ends a run: status is one of 'finished', 'failed', 'interrupted'.
  void end_run(int64_t run, const std::string& status, const std::string& error = "");
  std::string status(int64_t run);

 private:
  void require_run(int64_t run);
  void insert_episodes(int64_t run, int64_t iter, const std::vector<Episode>& episodes);
  int recover_abandoned_runs();

  Database db_;
  // Prepared once (after the schema exists) for the per-iteration hot path.
  std::optional<Statement> insert_metric_;
  std::optional<Statement> update_phase_end_;
  std::optional<Statement> insert_episode_;
  int recovered_ = 0;
};

// Process identity used to tell live writers from dead ones.
struct ProcessId {
  int64_t pid;
  int64_t start;  // start time in clock ticks since boot; 0 if unknown
};
ProcessId this_process();
// The identity of process `pid` as /proc shows it now (start 0 if it cannot be read).
ProcessId process_id(int64_t pid);
// True if the process `p` on this host still runs: not a zombie, and the same process (same
// start time), not a reused pid.
bool process_alive(const ProcessId& p);

}  // namespace tp::store
