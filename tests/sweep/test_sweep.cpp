// Sweeps: the grid and sweep.json, the Slurm script, and the local back end with a failing task, a
// task killed mid-run, Ctrl-C, and reruns that skip finished tasks and resume the others.
#include <gtest/gtest.h>
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <functional>
#include <thread>

#include "sweep/grid.h"
#include "sweep/sweep_file.h"
#include "store/sqlite.h"
#include "tests/shell/run_process.h"
#include "tests/sweep/sweep_test_util.h"

namespace tp::sweep {
namespace {

using test::Process;
using test::TempDir;
namespace fs = std::filesystem;

bool contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const SweepError& e) {
    return e.what();
  }
  return "(no error)";
}

TEST(SweepGrid, ExpandsDimensionsFirstSlowest) {
  TempDir dir;
  const std::string script = dir.write("s.lua", "");
  const Sweep s = make_sweep(dir.file("sw"), script, {"budget=10", "ppo.lr=3e-4"},
                             parse_over("seed=1,2 domain=tank,slide,pickplace"));
  ASSERT_EQ(s.tasks.size(), 6u);
  EXPECT_EQ(s.tasks[0].label(), "seed=1 domain=tank");
  EXPECT_EQ(s.tasks[1].label(), "seed=1 domain=slide");
  EXPECT_EQ(s.tasks[3].label(), "seed=2 domain=tank");
  EXPECT_EQ(s.tasks[5].args,
            (std::vector<std::string>{"budget=10", "ppo.lr=3e-4", "seed=2", "domain=pickplace"}));
  EXPECT_EQ(s.tasks[5].db, "task-005.db");
  EXPECT_EQ(s.tasks[5].log, "task-005.log");
  EXPECT_EQ(s.tasks[5].script, fs::absolute(script).lexically_normal().string());
}

TEST(SweepGrid, ScriptPlaceholdersPickTheScript) {
  TempDir dir;
  dir.write("ppo.lua", "");
  dir.write("temporal.lua", "");
  const Sweep s = make_sweep(dir.file("sw"), dir.file("{method}.lua"), {},
                             parse_over("method=ppo,temporal seed=3"));
  ASSERT_EQ(s.tasks.size(), 2u);
  EXPECT_EQ(fs::path(s.tasks[0].script).filename(), "ppo.lua");
  EXPECT_EQ(fs::path(s.tasks[1].script).filename(), "temporal.lua");
  EXPECT_EQ(s.tasks[1].args, std::vector<std::string>{"seed=3"});
}

TEST(SweepGrid, BadGridsAreClearErrors) {
  TempDir dir;
  const std::string script = dir.write("s.lua", "");
  const std::string d = dir.file("sw");
  EXPECT_EQ(error_of([] { parse_over("seed"); }), "--over: 'seed' is not key=value1,value2,...");
  EXPECT_EQ(error_of([] { parse_over("seed=1,,2"); }),
            "--over: seed has an empty value in 'seed=1,,2'");
  EXPECT_EQ(error_of([] { parse_over("seed=1,1"); }), "--over: seed=1 is listed twice");
  EXPECT_EQ(error_of([&] { make_sweep(d, script, {"db=x.db"}, {}); }),
            "argument 'db=x.db': the sweep sets db= for each task");
  EXPECT_EQ(error_of([&] { make_sweep(d, script, {}, parse_over("resume=1,2")); }),
            "--over resume: the sweep sets resume= for each task");
  EXPECT_EQ(error_of([&] { make_sweep(d, script, {"seed=1"}, parse_over("seed=1,2")); }),
            "seed is both a fixed argument and a dimension of --over");
  EXPECT_EQ(error_of([&] { make_sweep(d, dir.file("{m}.lua"), {}, parse_over("seed=1")); }),
            "script '" + dir.file("{m}.lua") + "' names {m}, which is not a dimension of --over");
  EXPECT_TRUE(
      contains(error_of([&] { make_sweep(d, dir.file("{m}.lua"), {}, parse_over("m=s,nothere")); }),
               "task 1 (m=nothere): no such script"));
}

TEST(SweepJson, RoundTripsAndRejectsDamage) {
  TempDir dir;
  const std::string script = dir.write("s.lua", "");
  fs::create_directory(dir.file("sw"));
  Sweep s =
      make_sweep(dir.file("sw"), script, {"name=a \"quoted\" name"}, parse_over("seed=1,2 x=p,q"));
  s.slurm_jobs = {"17", "18"};
  write_sweep_json(s);
  const Sweep r = read_sweep_json(dir.file("sw"));
  EXPECT_EQ(r.script, s.script);
  EXPECT_EQ(r.args, s.args);
  EXPECT_EQ(r.cwd, s.cwd);
  EXPECT_EQ(r.slurm_jobs, s.slurm_jobs);
  ASSERT_EQ(r.over.size(), 2u);
  EXPECT_EQ(r.over[1].values, (std::vector<std::string>{"p", "q"}));
  ASSERT_EQ(r.tasks.size(), 4u);
  for (size_t i = 0; i < 4; ++i) {
    EXPECT_EQ(r.tasks[i].label(), s.tasks[i].label());
    EXPECT_EQ(r.tasks[i].args, s.tasks[i].args);
    EXPECT_EQ(r.tasks[i].db, s.tasks[i].db);
  }
  dir.write("sw/sweep.json", "{\"format\": 1, \"tasks\": [");
  EXPECT_EQ(error_of([&] { read_sweep_json(dir.file("sw")); }),
            dir.file("sw/sweep.json") + " is not valid JSON");
  dir.write("sw/sweep.json", "{\"format\": 1}");
  EXPECT_EQ(error_of([&] { read_sweep_json(dir.file("sw")); }),
            dir.file("sw/sweep.json") + ": missing '$.script'");
  EXPECT_TRUE(contains(error_of([&] { read_sweep_json(dir.file("none")); }), "no sweep in"));
}

TEST(SweepSlurm, DryRunPrintsTheArrayScript) {
  TempDir dir;
  const std::string script = dir.write("s.lua", "");
  auto r = test::run_taskphase(dir, {"sweep",
                                     script,
                                     "budget=5",
                                     "--over",
                                     "seed=1,2,3",
                                     "--dir",
                                     dir.file("sw"),
                                     "--slurm",
                                     "--dry-run",
                                     "-j",
                                     "2",
                                     "--partition",
                                     "short",
                                     "--time",
                                     "0:20:00",
                                     "--cpus-per-task",
                                     "2",
                                     "--sbatch",
                                     "--mem=1G",
                                     "--sbatch",
                                     "--qos=low"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* line :
       {"#SBATCH --array=0-2%2\n", "#SBATCH --partition=short\n", "#SBATCH --time=0:20:00\n",
        "#SBATCH --cpus-per-task=2\n", "#SBATCH --mem=1G\n", "#SBATCH --qos=low\n",
        "#SBATCH --open-mode=append\n", " sweep --task \"$SLURM_ARRAY_TASK_ID\" '"}) {
    EXPECT_TRUE(contains(r.out, line)) << line << " missing from\n" << r.out;
  }
  EXPECT_TRUE(contains(r.out, "#SBATCH --output=" + dir.file("sw") + "/task-%3a.log\n")) << r.out;
  EXPECT_FALSE(fs::exists(dir.file("sw/sweep.sbatch")));
  // Another grid in the same directory is refused.
  r = test::run_taskphase(dir, {"sweep", script, "--over", "seed=1,2", "--dir", dir.file("sw"),
                                "--slurm", "--dry-run"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "holds another sweep")) << r.err;
  r = test::run_taskphase(dir, {"sweep", script, "--over", "seed=1", "--dry-run"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "go with --slurm")) << r.err;
}

std::vector<std::string> with_bin(std::vector<std::string> args) {
  args.insert(args.begin(), test::taskphase_bin());
  return args;
}

std::vector<std::string> writer_sweep(const TempDir& dir, const std::string& script,
                                      const std::vector<std::string>& extra) {
  std::vector<std::string> a{"sweep", script,         "iters=12", "--over", "seed=1,2,3",
                             "--dir", dir.file("sw"), "--local",  "-j",     "3"};
  a.insert(a.end(), extra.begin(), extra.end());
  return a;
}

TEST(SweepLocal, AFailingTaskIsReportedAndTheOthersFinish) {
  TempDir dir;
  const std::string script = dir.write("writer.lua", test::kSweepWriter);
  auto r = test::run_taskphase(dir, writer_sweep(dir, script, {"fail=2"}));
  EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "[FAILED] task 1 seed=2: exit status 1")) << r.out;
  EXPECT_TRUE(contains(r.out, "failed: ")) << r.out;
  EXPECT_TRUE(contains(r.out, "task asked to fail")) << r.out;
  EXPECT_TRUE(contains(r.out, "2 of 3 tasks finished, 1 failed (task 1)")) << r.out;
  EXPECT_EQ(test::count_rows(dir.file("sw/task-000.db"), "SELECT count(*) FROM metrics"), 12);
  EXPECT_EQ(test::count_rows(dir.file("sw/task-002.db"), "SELECT count(*) FROM metrics"), 12);
  EXPECT_TRUE(contains(test::read_file(dir.file("sw/task-001.log")), "task asked to fail"));
}

TEST(SweepLocal, AKilledTaskResumesOnRerunAndFinishedOnesAreSkipped) {
  TempDir dir;
  const std::string script = dir.write("writer.lua", test::kSweepWriter);
  const std::string db1 = dir.file("sw/task-001.db");
  {
    Process p(with_bin(writer_sweep(dir, script, {"sleep=0.15"})), dir, "", {}, "first");
    // Once task 1 has a checkpoint and more, its process is killed without warning.
    int64_t pid = 0;
    for (int i = 0; i < 400 && pid == 0; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
      try {
        if (fs::exists(db1) &&
            test::count_rows(db1, "SELECT count(*) FROM checkpoints WHERE iter >= 3") > 0) {
          pid = test::count_rows(db1, "SELECT pid FROM runs");
        }
      } catch (const std::exception&) {
        // The database is being created.
      }
    }
    ASSERT_GT(pid, 0) << p.out() << p.err();
    kill(static_cast<pid_t>(pid), SIGKILL);
    const auto r = p.wait(60);
    EXPECT_EQ(r.exit_code, 1) << r.out << r.err;
    EXPECT_TRUE(contains(r.out, "[FAILED] task 1 seed=2: killed by signal 9")) << r.out;
    EXPECT_TRUE(contains(r.out, "ended without closing its run")) << r.out;
    EXPECT_TRUE(contains(r.out, "2 of 3 tasks finished, 1 failed (task 1)")) << r.out;
  }
  const int64_t logged = test::count_rows(db1, "SELECT count(*) FROM metrics");
  EXPECT_LT(logged, 12);

  // The same command again (the same arguments: another grid in the directory is refused).
  auto r = test::run_taskphase(dir, writer_sweep(dir, script, {"sleep=0.15", "--merge"}));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "3 tasks, 2 finished before, 1 to run")) << r.out;
  EXPECT_TRUE(contains(r.out, "[start] task 1 seed=2: resuming run 1 from iteration ")) << r.out;
  EXPECT_TRUE(contains(r.out, "[done 3/3] task 1 seed=2: finished")) << r.out;
  EXPECT_FALSE(contains(r.out, "task 0 seed=1")) << r.out;
  // The resumed run holds every iteration once, with the values an uninterrupted run logs.
  EXPECT_EQ(test::count_rows(db1, "SELECT count(*) FROM metrics"), 12);
  EXPECT_EQ(test::count_rows(db1, "SELECT count(*) FROM metrics WHERE value <> 200 + iter"), 0);
  EXPECT_EQ(test::count_rows(db1, "SELECT count(*) FROM runs WHERE status = 'finished'"), 1);
  const std::string merged = dir.file("sw/merged.db");
  EXPECT_EQ(test::count_rows(merged, "SELECT count(*) FROM runs WHERE status = 'finished'"), 3);
  EXPECT_EQ(test::count_rows(merged, "SELECT count(*) FROM metrics"), 36);
  EXPECT_EQ(test::count_rows(merged, "SELECT count(*) FROM experiments"), 1);

  // Nothing left to do; the merge adds nothing. Without SCRIPT the directory names the sweep.
  r = test::run_taskphase(dir, {"sweep", "--dir", dir.file("sw"), "--merge"});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "3 tasks, 3 finished before, 0 to run")) << r.out;
  EXPECT_TRUE(contains(r.out, "0 runs added, 0 updated, 3 unchanged; 3 runs in all")) << r.out;
  r = test::run_taskphase(dir, {"sweep", "--status", "--dir", dir.file("sw")});
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "3 of 3 finished")) << r.out;
}

TEST(SweepLocal, InterruptedSweepStopsItsTasksAndGoesOnWhenRunAgain) {
  TempDir dir;
  const std::string script = dir.write("writer.lua", test::kSweepWriter);
  {
    Process p(with_bin(writer_sweep(dir, script, {"sleep=0.15"})), dir, "", {}, "first");
    // Interrupted once every task has a checkpoint to resume from.
    bool all = false;
    for (int i = 0; i < 1200 && !all; ++i) {
      std::this_thread::sleep_for(std::chrono::milliseconds(25));
      all = true;
      for (const char* db : {"sw/task-000.db", "sw/task-001.db", "sw/task-002.db"}) {
        try {
          all = all && fs::exists(dir.file(db)) &&
                test::count_rows(dir.file(db), "SELECT count(*) FROM checkpoints") > 0;
        } catch (const std::exception&) {
          all = false;  // being created
        }
      }
    }
    ASSERT_TRUE(all) << p.out() << p.err();
    p.signal(SIGINT);
    const auto r = p.wait(60);
    EXPECT_EQ(r.exit_code, 130) << r.out << r.err;
    EXPECT_TRUE(contains(r.out, "interrupted: 0 of 3 tasks finished")) << r.out;
  }
  for (const char* db : {"sw/task-000.db", "sw/task-001.db", "sw/task-002.db"}) {
    EXPECT_EQ(test::count_rows(dir.file(db),
                               "SELECT count(*) FROM runs WHERE status = "
                               "'interrupted'"),
              1)
        << db;
  }
  const auto r = test::run_taskphase(dir, writer_sweep(dir, script, {"sleep=0.15"}));
  EXPECT_EQ(r.exit_code, 0) << r.out << r.err;
  EXPECT_TRUE(contains(r.out, "[start] task 0 seed=1: resuming run 1")) << r.out;
  EXPECT_TRUE(contains(r.out, "3 of 3 tasks finished")) << r.out;
}

}  // namespace
}  // namespace tp::sweep
