// `taskphase sweep SCRIPT key=value... --over '...'`: a grid of runs, locally or on Slurm.
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "shell/commands.h"
#include "store/merge.h"
#include "sweep/grid.h"
#include "sweep/local.h"
#include "sweep/slurm.h"
#include "sweep/sweep_file.h"
#include "sweep/task_state.h"

namespace tp::shell {
namespace {

namespace fs = std::filesystem;
using namespace tp::sweep;

bool parse_int(const std::string& s, int& out) {
  try {
    size_t used = 0;
    out = std::stoi(s, &used);
    return used == s.size();
  } catch (const std::exception&) {
    return false;
  }
}

// The sweep the command line names: a new one, the same one again, or (no SCRIPT) the one DIR
// holds.
Sweep open_sweep(const std::string& dir, const std::string& script,
                 const std::vector<std::string>& args, const std::vector<Dimension>& over) {
  if (script.empty()) {
    if (!args.empty() || !over.empty()) {
      throw SweepError("key=value arguments and --over need a SCRIPT before them");
    }
    return read_sweep_json(dir);
  }
  Sweep fresh = make_sweep(dir, script, args, over);
  if (!sweep_json_exists(dir)) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw SweepError("cannot create the sweep directory " + dir + ": " + ec.message());
    write_sweep_json(fresh);
    return fresh;
  }
  Sweep old = read_sweep_json(dir);
  bool same = old.tasks.size() == fresh.tasks.size();
  for (size_t i = 0; same && i < old.tasks.size(); ++i) {
    same = old.tasks[i].script == fresh.tasks[i].script && old.tasks[i].args == fresh.tasks[i].args;
  }
  if (!same) {
    throw SweepError(dir +
                     " holds another sweep (its sweep.json lists other tasks); give another "
                     "--dir, or no SCRIPT to go on with the one it holds");
  }
  return old;
}

int sweep_main(int argc, char** argv) {
  std::string dir, script, merge_out;
  std::vector<std::string> args;
  std::vector<Dimension> over;
  bool local = false, slurm = false, status = false, dry_run = false, wait = false, merge = false;
  int jobs = 1, task = -1;
  double poll_s = 10;
  SlurmOptions so;
  std::vector<std::string> positional;
  auto usage = [](const std::string& msg) {
    std::fprintf(stderr, "taskphase sweep: %s (see taskphase sweep --help)\n", msg.c_str());
    return 2;
  };
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto value = [&](std::string& out) {
      if (i + 1 >= argc) return false;
      out = argv[++i];
      return true;
    };
    std::string v;
    if (a == "--over") {
      if (!value(v)) return usage("--over needs 'key=v1,v2 ...'");
      try {
        for (auto& d : parse_over(v)) over.push_back(std::move(d));
      } catch (const SweepError& e) {
        return usage(e.what());
      }
    } else if (a == "--dir") {
      if (!value(dir)) return usage("--dir needs a directory");
    } else if (a == "--local") {
      local = true;
    } else if (a == "-j" || (a.rfind("-j", 0) == 0 && a.size() > 2)) {
      if (a == "-j" ? !value(v) : (v = a.substr(2), false)) return usage("-j needs a number");
      if (!parse_int(v, jobs) || jobs < 1) return usage("-j " + v + ": not a positive number");
    } else if (a == "--slurm") {
      slurm = true;
    } else if (a == "--partition") {
      if (!value(so.partition)) return usage("--partition needs a name");
    } else if (a == "--time") {
      if (!value(so.time)) return usage("--time needs a time limit such as 2:00:00");
    } else if (a == "--cpus-per-task") {
      if (!value(v) || !parse_int(v, so.cpus_per_task) || so.cpus_per_task < 1) {
        return usage("--cpus-per-task needs a positive number");
      }
    } else if (a == "--sbatch") {
      if (!value(v)) return usage("--sbatch needs an option such as --mem=4G");
      so.extra.push_back(v);
    } else if (a == "--dry-run") {
      dry_run = true;
    } else if (a == "--wait") {
      wait = true;
    } else if (a == "--poll") {
      if (!value(v)) return usage("--poll needs seconds");
      try {
        poll_s = std::stod(v);
      } catch (const std::exception&) {
        poll_s = -1;
      }
      if (!(poll_s > 0)) return usage("--poll " + v + ": not a positive number of seconds");
    } else if (a == "--status") {
      status = true;
    } else if (a == "--merge") {
      merge = true;
    } else if (a == "--merge-to") {
      if (!value(merge_out)) return usage("--merge-to needs a database path");
      merge = true;
    } else if (a == "--task") {
      if (!value(v) || !parse_int(v, task) || task < 0) return usage("--task needs a task index");
    } else if (a.size() > 1 && a[0] == '-') {
      return usage("unknown option '" + a + "'");
    } else {
      positional.push_back(a);
    }
  }
  if (local + slurm + status > 1) return usage("choose one of --local, --slurm and --status");
  if (task >= 0) {
    // --task K DIR: what one Slurm array element runs.
    if (positional.size() != 1 || !dir.empty()) return usage("--task K takes the sweep directory");
    try {
      return exec_task(read_sweep_json(positional[0]), task);
    } catch (const std::exception& e) {
      std::fprintf(stderr, "taskphase sweep: %s\n", e.what());
      return 1;
    }
  }
  for (const std::string& p : positional) {
    if (script.empty() && p.find('=') == std::string::npos) {
      script = p;
    } else if (p.find('=') != std::string::npos && !script.empty()) {
      args.push_back(p);
    } else {
      return usage("unexpected argument '" + p + "' (SCRIPT first, then key=value)");
    }
  }
  if (dir.empty()) {
    if (script.empty()) return usage("give a SCRIPT, or --dir DIR of an existing sweep");
    std::string stem = fs::path(script).stem().string();
    std::string clean;
    for (char c : stem) clean += (c == '{' || c == '}') ? "" : std::string(1, c);
    dir = "sweep-" + clean;
  }
  if ((dry_run || wait || !so.partition.empty() || !so.time.empty() || so.cpus_per_task ||
       !so.extra.empty()) &&
      !slurm) {
    return usage(
        "--dry-run, --wait, --partition, --time, --cpus-per-task and --sbatch go with "
        "--slurm");
  }
  if (slurm && dry_run && merge) return usage("--dry-run submits nothing to merge");
  if (slurm && merge && !wait) return usage("--slurm --merge needs --wait (merging comes after)");
  try {
    Sweep s = status && script.empty() ? read_sweep_json(dir) : open_sweep(dir, script, args, over);
    if (s.tasks.empty()) throw SweepError("the sweep has no tasks");
    int rc = 0;
    if (status) return print_status(s, so);
    if (slurm) {
      so.max_parallel = jobs > 1 ? jobs : 0;
      rc = submit_slurm(s, so, dry_run);
      if (rc == 0 && wait && !dry_run) rc = wait_slurm(s, so, poll_s);
    } else {
      rc = run_local(s, jobs);
      if (rc == 130) return rc;
    }
    if (merge) {
      const int mrc = merge_tasks(s, merge_out.empty() ? s.path("merged.db") : merge_out);
      if (rc == 0) rc = mrc;
    }
    return rc;
  } catch (const SweepError& e) {
    std::fprintf(stderr, "taskphase sweep: %s\n", e.what());
    return 1;
  } catch (const store::MergeError& e) {
    std::fprintf(stderr, "taskphase sweep: merge: %s\n", e.what());
    return 1;
  }
}

}  // namespace

extern const Command command_sweep{
    "sweep",
    "[SCRIPT [key=value ...]] [--over 'key=v1,v2 ...'] [--dir DIR] [--local [-j N] | --slurm "
    "[options] | --status] [--merge] [--merge-to OUT.db]",
    "run a grid of runs as separate processes, locally or as a Slurm job array",
    "Expands the grid into tasks, one `taskphase run SCRIPT key=value ...` each, every task "
    "writing\n"
    "its own results database DIR/task-NNN.db (log DIR/task-NNN.log). DIR/sweep.json lists the\n"
    "tasks, their arguments and files. Running the same command again goes on with the sweep:\n"
    "finished tasks are skipped, an unfinished one resumes from its last checkpoint (resume=RUN,\n"
    "scripts/lib/experiment.lua) or, without one, starts again.\n\n"
    "grid:\n"
    "  --over 'k=v1,v2 k2=a,b'  dimensions separated by blanks, values by commas; may be "
    "repeated.\n"
    "                The first dimension varies slowest: seed=1,2 domain=tank,slide is the tasks\n"
    "                (1, tank), (1, slide), (2, tank), (2, slide).\n"
    "  SCRIPT        may name dimensions as {key}: 'scripts/{method}.lua' --over\n"
    "                'method=ppo,temporal' picks the script, and method= is not passed on.\n"
    "  key=value     fixed arguments of every task; db= and resume= are the sweep's own.\n"
    "  --dir DIR     the sweep directory (default sweep-SCRIPTNAME); without SCRIPT, the sweep\n"
    "                DIR/sweep.json holds.\n\n"
    "back ends:\n"
    "  --local       (the default) runs the tasks here, -j N at a time (default 1), with one line\n"
    "                per task started and ended; a failed task is reported and the others go on.\n"
    "                Ctrl-C stops every task (their runs end interrupted, resumable).\n"
    "  --slurm       writes DIR/sweep.sbatch, an `sbatch --array` script whose element K runs\n"
    "                `taskphase sweep --task K DIR`, and submits it; tasks finished or still in\n"
    "                the queue are left out, so submitting again resumes what did not finish.\n"
    "                -j N throttles the array to N elements at a time (%N).\n"
    "    --partition P, --time T, --cpus-per-task C   the matching #SBATCH lines\n"
    "    --sbatch OPTION   one more #SBATCH line, e.g. --sbatch --mem=4G (may be repeated)\n"
    "    --dry-run   print the script, submit nothing\n"
    "    --wait      after submitting, poll squeue (every --poll S seconds, default 10) until\n"
    "                the sweep's elements have left the queue, one line per task\n"
    "  --status      each task's state, from its database, squeue and (when the cluster keeps\n"
    "                accounting) sacct\n"
    "  --task K DIR  run task K of the sweep in DIR in the foreground (what an array element "
    "does)\n\n"
    "merging:\n"
    "  --merge       at the end, `taskphase merge` every task database into DIR/merged.db (or\n"
    "                --merge-to OUT.db); with --slurm it needs --wait\n\n"
    "exit status: 0 when every task finished, 1 if one failed or the sweep could not run, 2 for\n"
    "bad arguments, 130 if interrupted.\n",
    sweep_main};

}  // namespace tp::shell
