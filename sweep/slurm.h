// The Slurm back end of sweeps: the tasks as a job array, its queue, and every task's state beside
// it.
#pragma once

#include <string>
#include <utility>
#include <vector>

#include "sweep/grid.h"

namespace tp::sweep {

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

}  // namespace tp::sweep
