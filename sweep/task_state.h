// Where each task of a sweep stands, read from its own results database; how to start it again;
// merging the task databases.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "sweep/grid.h"

namespace tp::sweep {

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

// One line saying how a task that is no longer running stands.
std::string describe_end(const Sweep& s, const Task& t);

// Merges every task database that exists into `out`. Returns the exit status.
int merge_tasks(const Sweep& s, const std::string& out);

}  // namespace tp::sweep
