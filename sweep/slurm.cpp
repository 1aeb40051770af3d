// Slurm sweeps: sbatch, squeue and sacct run as child processes, their output parsed.
#include "sweep/slurm.h"

#include <spawn.h>
#include <sys/select.h>
#include <sys/wait.h>
#include <unistd.h>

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

#include "sweep/local.h"
#include "sweep/sweep_file.h"
#include "sweep/task_state.h"
#include "sweep/text.h"

namespace tp::sweep {
namespace {

namespace fs = std::filesystem;
using text::absolute;
using text::index_width;
using text::shell_quote;
using text::split;
using text::trim;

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

}  // namespace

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
    if (!array.empty()) array += ',';
    array += std::to_string(tasks[i]);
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

}  // namespace tp::sweep
