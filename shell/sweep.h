// Sweeps: a grid of `taskphase run` tasks, each writing its own results database in a sweep
// directory, run by local processes or as a Slurm job array.
#pragma once

#include <cstdint>
#include <optional>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace tp::shell::sweep {

// Bad sweep arguments, an unreadable sweep directory, a failed Slurm command.
struct SweepError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// One axis of the grid: `key=v1,v2,...`.
struct Dimension {
  std::string key;
  std::vector<std::string> values;
};

struct Task {
  int index = 0;
  std::vector<std::pair<std::string, std::string>> values;  // this task's point of the grid
  std::string script;                                       // absolute path
  std::vector<std::string> args;  // key=value for `taskphase run`, without db=/resume=
  std::string db;                 // file names inside the sweep directory
  std::string log;
  std::string label() const;  // "seed=1 domain=tank"
};

struct Sweep {
  std::string dir;     // as given (relative paths stay relative to the current directory)
  std::string script;  // as given; {key} placeholders name grid dimensions
  std::vector<std::string> args;
  std::vector<Dimension> over;
  std::string cwd;  // the directory tasks run in (where the sweep was created)
  std::vector<Task> tasks;
  std::vector<std::string> slurm_jobs;  // every job id submitted for this sweep

  std::string path(const std::string& file) const;  // a file inside the sweep directory
};

// Parses "seed=1,2,3 domain=tank,slide" (dimensions separated by blanks).
std::vector<Dimension> parse_over(const std::string& spec);

// Expands the grid (the first dimension varies slowest) into tasks. Fails on a reserved key
// (db, resume), a key both fixed and swept, a placeholder of the script that names no dimension,
// or a script that does not exist.
Sweep make_sweep(const std::string& dir, const std::string& script,
                 const std::vector<std::string>& args, const std::vector<Dimension>& over);

// sweep.json in the sweep directory: written atomically, read back with every task.
void write_sweep_json(const Sweep& s);
Sweep read_sweep_json(const std::string& dir);
bool sweep_json_exists(const std::string& dir);

// Where a task stands, read from its database.
enum class State { not_started, running, interrupted, failed, finished };
const char* state_name(State s);

struct TaskStatus {
  State state = State::not_started;
  int runs = 0;                       // runs in the task's database
  int64_t run = 0;                    // the run a resume continues (the only one)
  std::optional<int64_t> checkpoint;  // its latest checkpoint's iteration
  std::string error;                  // a failed run's error text
  std::string host;                   // a running run's writer
  int64_t pid = 0;
  int64_t last_iter = -1;
};

// Reads the task's database without writing to it (from any host). A run still marked running
// is reported as running; whether its writer lives is the caller's question.
TaskStatus task_status(const Sweep& s, const Task& t);

// How to start a task now: the `taskphase run` arguments (after the binary), or nothing when the
// task is finished. An unfinished single run with a checkpoint is resumed (resume=ID), after
// marking it interrupted if it still says running (the caller guarantees that no attempt of this
// task is alive); anything else starts again from an empty database.
struct Launch {
  std::vector<std::string> args;
  std::string how;  // "new run", "resuming run 3 from iteration 12", ...
};
std::optional<Launch> prepare_launch(const Sweep& s, const Task& t);

// The path of the running taskphase executable (what tasks and array elements run).
std::string self_executable();

// --local: up to `jobs` task processes at once; returns the exit status of the sweep (0 when every
// task finished, 1 if any failed, 130 if interrupted).
int run_local(const Sweep& s, int jobs);

// --task K: prepares task K and replaces this process with its `taskphase run`.
int exec_task(const Sweep& s, int index);

struct SlurmOptions {
  std::string partition;
  std::string time;
  int cpus_per_task = 0;           // 0: not set
  int max_parallel = 0;            // array throttle (%N); 0: not set
  std::vector<std::string> extra;  // more #SBATCH lines, e.g. "--mem=4G"
  std::string sbatch = "sbatch", squeue = "squeue", sacct = "sacct";
};

// Array elements of this sweep's jobs still in the queue: task index -> "PENDING", "RUNNING", ...
std::vector<std::pair<int, std::string>> slurm_queue(const Sweep& s, const SlurmOptions& o);
// The batch script running `tasks` as array elements.
std::string slurm_script(const Sweep& s, const SlurmOptions& o, const std::vector<int>& tasks);
// Submits every task that is neither finished nor in the queue; with dry_run prints the script
// instead. Returns the exit status.
int submit_slurm(Sweep& s, const SlurmOptions& o, bool dry_run);
// Polls the queue until no element of this sweep is left in it, printing a line per task that
// leaves it. Returns 0 when every task finished, 1 otherwise.
int wait_slurm(const Sweep& s, const SlurmOptions& o, double poll_s);

// A table of every task's state (with Slurm's view when the sweep has jobs). Returns 0 when
// every task finished, 1 otherwise.
int print_status(const Sweep& s, const SlurmOptions& o);

// Merges every task database that exists into `out`. Returns the exit status.
int merge_tasks(const Sweep& s, const std::string& out);

}  // namespace tp::shell::sweep
