// Local sweeps: a lock on the sweep directory, up to -j task processes, Ctrl-C passed on once.
#include "sweep/local.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <optional>
#include <vector>

#include "store/results_store.h"
#include "sweep/task_state.h"
#include "sweep/text.h"

namespace tp::sweep {
namespace {

namespace fs = std::filesystem;
using text::trim;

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

}  // namespace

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

}  // namespace tp::sweep
