// The Slurm back end on a real single-node Slurm that the test starts (munged, slurmctld, slurmd
// from a temporary configuration) and stops by process id: a 4-task sweep submitted, one element
// cancelled mid-run and resubmitted, merged, and compared with the same sweep run locally.
// Exits 77 (skipped) when the Slurm packages are missing.
#include <arpa/inet.h>
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <pwd.h>
#include <signal.h>
#include <sys/socket.h>

#include <chrono>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <regex>
#include <thread>

#include "tests/shell/run_process.h"
#include "tests/sweep/sweep_test_util.h"

namespace tp::test {
namespace {

namespace fs = std::filesystem;

// Where a program is: PATH, then the sbin directories a non-root PATH may lack.
std::string find_program(const std::string& name) {
  std::vector<std::string> dirs;
  if (const char* path = std::getenv("PATH")) {
    std::string p = path;
    for (size_t b = 0, e; b <= p.size(); b = e + 1) {
      e = p.find(':', b);
      if (e == std::string::npos) e = p.size();
      dirs.push_back(p.substr(b, e - b));
    }
  }
  for (const char* d : {"/usr/sbin", "/sbin", "/usr/local/sbin"}) dirs.emplace_back(d);
  for (const auto& d : dirs) {
    const fs::path f = fs::path(d) / name;
    if (!d.empty() && access(f.c_str(), X_OK) == 0) return f.string();
  }
  return "";
}

int free_port() {
  const int fd = socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = 0;
  socklen_t len = sizeof a;
  if (fd < 0 || bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 ||
      getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) != 0) {
    throw std::runtime_error("cannot find a free port");
  }
  close(fd);
  return ntohs(a.sin_port);
}

// A daemon started in the foreground, so its pid is the child's; stopped by that pid with
// SIGTERM, then SIGKILL if it has not ended after 10 s.
class Daemon {
 public:
  Daemon(const std::vector<std::string>& argv, const TempDir& dir, const std::string& tag)
      : log_(dir.file(tag + ".out")) {
    posix_spawn_file_actions_t fa;
    posix_spawn_file_actions_init(&fa);
    posix_spawn_file_actions_addopen(&fa, 0, "/dev/null", O_RDONLY, 0);
    posix_spawn_file_actions_addopen(&fa, 1, log_.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
    posix_spawn_file_actions_adddup2(&fa, 1, 2);
    std::vector<std::string> copy = argv;
    std::vector<char*> args;
    for (auto& a : copy) args.push_back(a.data());
    args.push_back(nullptr);
    if (posix_spawn(&pid_, args[0], &fa, nullptr, args.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&fa);
    if (pid_ < 0) throw std::runtime_error("cannot start " + argv[0]);
  }
  ~Daemon() { stop(); }
  Daemon(const Daemon&) = delete;
  Daemon& operator=(const Daemon&) = delete;
  void stop() {
    if (pid_ < 0) return;
    kill(pid_, SIGTERM);
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(10);
    while (waitpid(pid_, nullptr, WNOHANG) == 0) {
      if (std::chrono::steady_clock::now() > deadline) {
        kill(pid_, SIGKILL);
        waitpid(pid_, nullptr, 0);
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
    }
    pid_ = -1;
  }
  bool alive() {
    if (pid_ > 0 && waitpid(pid_, nullptr, WNOHANG) == pid_) pid_ = -1;  // reaped: never kill it
    return pid_ > 0;
  }
  std::string output() const { return read_file(log_); }

 private:
  pid_t pid_ = -1;
  std::string log_;
};

// munged + slurmctld + slurmd for one node (this host, 2 CPUs) with everything in `dir`.
class MiniSlurm {
 public:
  explicit MiniSlurm(const TempDir& dir) : dir_(dir) {
    const std::string d = dir.path.string();
    fs::create_directories(d + "/state");
    fs::create_directories(d + "/spool");
    {
      std::ofstream key(d + "/munge.key", std::ios::binary);
      std::ifstream rnd("/dev/urandom", std::ios::binary);
      std::string bytes(1024, '\0');
      rnd.read(bytes.data(), static_cast<std::streamsize>(bytes.size()));
      key << bytes;
    }
    fs::permissions(d + "/munge.key", fs::perms::owner_read | fs::perms::owner_write);
    char host[256] = {0};
    gethostname(host, sizeof host - 1);
    const passwd* pw = getpwuid(getuid());
    const std::string user = pw ? pw->pw_name : "root";
    conf_ = d + "/slurm.conf";
    std::ofstream c(conf_);
    c << "ClusterName=tptest\n"
      << "SlurmctldHost=" << host << "(127.0.0.1)\n"
      << "SlurmUser=" << user << "\nSlurmdUser=" << user << "\n"
      << "SlurmctldPort=" << free_port() << "\nSlurmdPort=" << free_port() << "\n"
      << "AuthType=auth/munge\nCredType=cred/munge\n"
      << "AuthInfo=socket=" << d << "/munge.sock\n"
      << "StateSaveLocation=" << d << "/state\nSlurmdSpoolDir=" << d << "/spool\n"
      << "SlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d << "/slurmd.pid\n"
      << "SlurmctldLogFile=" << d << "/slurmctld.log\nSlurmdLogFile=" << d << "/slurmd.log\n"
      << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
      << "SelectType=select/cons_tres\nSelectTypeParameters=CR_CPU\n"
      << "SchedulerType=sched/builtin\nReturnToService=2\nMpiDefault=none\n"
      << "JobAcctGatherType=jobacct_gather/none\nAccountingStorageType=accounting_storage/none\n"
      << "JobCompType=jobcomp/none\nMailProg=/bin/true\nKillWait=2\nMinJobAge=300\n"
      << "NodeName=" << host << " NodeAddr=127.0.0.1 CPUs=2 State=UNKNOWN\n"
      << "PartitionName=debug Nodes=" << host << " Default=YES MaxTime=INFINITE State=UP\n";
    c.close();
    // Every Slurm command of the test and of the sweep talks to this controller only.
    setenv("SLURM_CONF", conf_.c_str(), 1);
    munged_ = std::make_unique<Daemon>(
        std::vector<std::string>{
            find_program("munged"), "-F", "-f", "--socket=" + d + "/munge.sock",
            "--key-file=" + d + "/munge.key", "--log-file=" + d + "/munged.log",
            "--pid-file=" + d + "/munged.pid", "--seed-file=" + d + "/munged.seed"},
        dir, "munged");
    wait_for([&] { return fs::exists(d + "/munge.sock"); }, 10);
    ctld_ = std::make_unique<Daemon>(
        std::vector<std::string>{find_program("slurmctld"), "-D", "-f", conf_}, dir, "slurmctld");
    slurmd_ = std::make_unique<Daemon>(
        std::vector<std::string>{find_program("slurmd"), "-D", "-f", conf_}, dir, "slurmd");
    ready_ = wait_for(
        [&] {
          return trim(capture({find_program("sinfo"), "-h", "-o", "%t"})).rfind("idle", 0) == 0;
        },
        40);
  }
  ~MiniSlurm() {
    // Jobs first (only this controller's: SLURM_CONF), then the daemons in reverse order.
    if (ctld_ && ctld_->alive()) capture({find_program("scancel"), "--me"});
    slurmd_.reset();
    ctld_.reset();
    munged_.reset();
    unsetenv("SLURM_CONF");
  }
  bool ready() const { return ready_; }
  std::string logs() const {
    std::string out;
    for (const char* f : {"slurmctld.log", "slurmd.log", "munged.log"}) {
      const std::string text = read_file(dir_.file(f));
      out +=
          std::string("--- ") + f + "\n" + text.substr(text.size() > 3000 ? text.size() - 3000 : 0);
    }
    for (const Daemon* dm : {munged_.get(), ctld_.get(), slurmd_.get()}) {
      if (dm) out += dm->output();
    }
    return out;
  }

  static std::string trim(std::string s) {
    while (!s.empty() && (s.back() == '\n' || s.back() == ' ')) s.pop_back();
    return s;
  }
  // Runs a command to completion and returns its standard output.
  std::string capture(const std::vector<std::string>& argv) const {
    Process p(argv, dir_, "", {}, "cmd");
    return p.wait(30).out;
  }
  template <class Pred>
  static bool wait_for(Pred pred, double seconds) {
    const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(seconds);
    while (std::chrono::steady_clock::now() < deadline) {
      if (pred()) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(200));
    }
    return false;
  }

 private:
  const TempDir& dir_;
  std::string conf_;
  std::unique_ptr<Daemon> munged_, ctld_, slurmd_;
  bool ready_ = false;
};

// A tank temporal-phasing run of 32 iterations with a checkpoint every other one (about 8 s of CPU
// on an idle core, the behaviour-cloning warm start included): element 0 has about 29 iterations
// (several seconds) left when it is cancelled. With 8 iterations an idle machine finished it
// before scancel took effect.
const std::vector<std::string> kTinyRun = {
    "domain=tank",  "preset=quick",    "budget=65536",       "n=4",       "steps=2048",
    "eval_every=8", "eval_episodes=2", "checkpoint_every=2", "threads=1", "final_eval=0",
    "env.episode_steps=2048"};

std::vector<std::string> sweep_args(const std::string& dir, std::vector<std::string> extra) {
  std::vector<std::string> a{taskphase_bin(), "sweep",
                             std::string(TP_SOURCE_DIR) + "/scripts/temporal.lua"};
  a.insert(a.end(), kTinyRun.begin(), kTinyRun.end());
  a.insert(a.end(), {"--over", "seed=1,2,3,4", "--dir", dir});
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

TEST(SweepSlurm, ArraySweepWithAResubmissionMergesToWhatTheLocalSweepGives) {
  TempDir dir;
  MiniSlurm slurm(dir);
  ASSERT_TRUE(slurm.ready()) << "the test's Slurm did not come up:\n" << slurm.logs();
  const std::string on_slurm = dir.file("on-slurm"), local = dir.file("local");

  Process submit(sweep_args(on_slurm, {"--slurm", "--cpus-per-task", "1"}), dir, "", {}, "submit");
  auto r = submit.wait(60);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err << slurm.logs();
  std::smatch m;
  ASSERT_TRUE(std::regex_search(r.out, m, std::regex("submitted job ([0-9]+), 4 tasks"))) << r.out;
  const std::string job = m[1];

  // Element 0 is cancelled once it has a checkpoint and has gone on past it. The waits are
  // generous: on a busy machine the tasks take many times their CPU time.
  const std::string db0 = on_slurm + "/task-000.db";
  const bool caught = MiniSlurm::wait_for(
      [&] {
        try {
          return fs::exists(db0) &&
                 count_rows(db0, "SELECT count(*) FROM checkpoints WHERE iter >= 2") > 0;
        } catch (const std::exception&) {
          return false;
        }
      },
      400);
  ASSERT_TRUE(caught) << read_file(on_slurm + "/task-000.log") << slurm.logs();
  slurm.capture({find_program("scancel"), job + "_0"});
  ASSERT_TRUE(MiniSlurm::wait_for(
      [&] {
        const std::string q = slurm.capture({find_program("squeue"), "-h", "-r", "-o", "%i"});
        return !contains("\n" + q, "\n" + job + "_0\n");
      },
      60));
  EXPECT_NE(count_rows(db0, "SELECT count(*) FROM runs WHERE status = 'finished'"), 1)
      << "element 0 finished before it was cancelled";

  // Submitting again sends task 0 alone (the others are finished or still queued), resumed.
  Process again(sweep_args(on_slurm, {"--slurm", "--wait", "--poll", "0.5", "--merge"}), dir, "",
                {}, "again");
  r = again.wait(600);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err << slurm.logs();
  EXPECT_TRUE(std::regex_search(r.out, std::regex("submitted job [0-9]+, 1 tasks"))) << r.out;
  EXPECT_TRUE(contains(r.out, "4 of 4 tasks finished")) << r.out;
  EXPECT_TRUE(contains(read_file(on_slurm + "/task-000.log"), "resuming run 1 from iteration"))
      << read_file(on_slurm + "/task-000.log");

  r = Process(sweep_args(on_slurm, {"--slurm"}), dir, "", {}, "third").wait(60);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "nothing to submit (4 finished, 0 in the queue)")) << r.out;
  r = Process({taskphase_bin(), "sweep", "--status", "--dir", on_slurm}, dir, "", {}, "status")
          .wait(60);
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "4 of 4 finished")) << r.out;

  r = Process(sweep_args(local, {"--local", "-j", "2", "--merge"}), dir, "", {}, "local").wait(600);
  ASSERT_EQ(r.exit_code, 0) << r.out << r.err;

  const auto a = comparable_rows(on_slurm + "/merged.db");
  const auto b = comparable_rows(local + "/merged.db");
  EXPECT_EQ(count_rows(on_slurm + "/merged.db", "SELECT count(*) FROM runs"), 4);
  EXPECT_GT(a.size(), 50u);
  EXPECT_EQ(a, b) << "the merged Slurm sweep differs from the local one: " << row_difference(a, b);
}

}  // namespace
}  // namespace tp::test

int main(int argc, char** argv) {
  std::string missing;
  for (const char* p : {"munged", "slurmctld", "slurmd", "sbatch", "squeue", "scancel", "sinfo"}) {
    if (tp::test::find_program(p).empty()) missing += std::string(missing.empty() ? "" : ", ") + p;
  }
  if (!missing.empty()) {
    std::printf(
        "SKIPPED: the Slurm test needs %s (Debian: slurmctld slurmd slurm-client munge; "
        "tools/install-deps.sh installs them)\n",
        missing.c_str());
    return 77;
  }
  ::testing::InitGoogleTest(&argc, argv);
  return RUN_ALL_TESTS();
}
