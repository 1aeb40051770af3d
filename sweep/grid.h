// Sweeps: a grid of `taskphase run` tasks, each writing its own results database in a sweep
// directory; the grid and its expansion into tasks.
#pragma once

#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

namespace tp::sweep {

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

}  // namespace tp::sweep
