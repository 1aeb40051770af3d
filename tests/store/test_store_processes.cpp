// Results store across real writer processes: SIGKILL mid-run, concurrent writers, resume.
#include <gtest/gtest.h>
#include <signal.h>

#include <algorithm>
#include <string>

#include "store/results_store.h"
#include "tests/shell/run_process.h"

namespace tp::store {
namespace {

using test::Process;
using test::TempDir;

// Logs iterations with three metrics and two episodes each, printing the iteration after its
// transaction committed; runs until killed when iters = 0.
constexpr const char* kWriter = R"(
local db = taskphase.store.open(arg.db)
local run = db:new_run{name = arg.name, seed = arg.seed or 0, config = {writer = arg.name}}
run:phase(0.5, 0)
local i = 0
while arg.iters == 0 or i < arg.iters do
  run:log(i, {a = i, b = 2 * i, c = 3 * i}, {env_steps = 10 * i,
          episodes = {{ret = i, length = 1}, {ret = -i, length = 2}}})
  print(i)
  io.stdout:flush()
  i = i + 1
end
run:finish()
)";

int64_t count(Database& db, const std::string& sql) {
  auto st = db.prepare(sql);
  EXPECT_TRUE(st.step());
  return st.integer(0);
}

TEST(StoreCrash, SigkilledWriterKeepsEveryCommittedIteration) {
  TempDir dir;
  const std::string db_path = dir.file("r.db");
  const std::string script = dir.write("writer.lua", kWriter);
  Process p({test::taskphase_bin(), "run", script, "db=" + db_path, "name=w", "iters=0"}, dir, "",
            {}, "w");
  // Wait until it has committed a good number of iterations, then kill it without warning.
  ASSERT_TRUE(p.wait_for_output([](const std::string& out) {
    return std::count(out.begin(), out.end(), '\n') >= 50;
  })) << p.err();
  p.signal(SIGKILL);
  const auto r = p.wait();
  EXPECT_EQ(r.signal, SIGKILL);
  const int64_t printed = std::count(r.out.begin(), r.out.end(), '\n');

  ResultsStore s(db_path);
  Database& db = s.db();
  auto ic = db.prepare("PRAGMA integrity_check");
  ASSERT_TRUE(ic.step());
  EXPECT_EQ(ic.text(0), "ok");
  ic.reset();
  EXPECT_EQ(s.recovered_runs(), 1);
  EXPECT_EQ(s.status(1), "interrupted");
  // Every printed iteration was committed, and every committed iteration is complete: the
  // iterations are 0..n-1 without gaps, each with all three metrics and both episodes.
  const int64_t iters = count(db, "SELECT count(DISTINCT iter) FROM metrics");
  EXPECT_GE(iters, printed);
  EXPECT_LE(iters, printed + 1);  // the one being logged when the signal came may be complete
  EXPECT_EQ(count(db, "SELECT max(iter) + 1 FROM metrics"), iters);
  EXPECT_EQ(count(db, "SELECT count(*) FROM metrics"), 3 * iters);
  EXPECT_EQ(count(db, "SELECT count(*) FROM episodes"), 2 * iters);
  EXPECT_EQ(count(db, "SELECT count(*) FROM metrics WHERE key = 'c' AND value <> 3 * iter"), 0);
  EXPECT_EQ(count(db, "SELECT last_iter FROM phases"), iters - 1);
}

TEST(StoreConcurrency, TwoWriterProcessesBothSucceed) {
  TempDir dir;
  const std::string db_path = dir.file("r.db");
  const std::string script = dir.write("writer.lua", kWriter);
  Process a({test::taskphase_bin(), "run", script, "db=" + db_path, "name=a", "iters=300"}, dir, "",
            {}, "a");
  Process b({test::taskphase_bin(), "run", script, "db=" + db_path, "name=b", "iters=300"}, dir, "",
            {}, "b");
  const auto ra = a.wait(), rb = b.wait();
  EXPECT_EQ(ra.exit_code, 0) << ra.err;
  EXPECT_EQ(rb.exit_code, 0) << rb.err;
  ResultsStore s(db_path);
  Database& db = s.db();
  EXPECT_EQ(count(db, "SELECT count(*) FROM runs WHERE status = 'finished'"), 2);
  EXPECT_EQ(count(db, "SELECT count(*) FROM metrics"), 2 * 300 * 3);
  EXPECT_EQ(count(db, "SELECT count(*) FROM episodes"), 2 * 300 * 2);
  EXPECT_EQ(count(db, "SELECT count(DISTINCT run) FROM metrics WHERE iter = 299"), 2);
}

TEST(StoreResume, InterruptedRunContinuesFromItsCheckpoint) {
  TempDir dir;
  const std::string db_path = dir.file("r.db");
  // First process: logs 5 iterations, checkpoints, then is interrupted by SIGINT while busy.
  const std::string first = dir.write("first.lua", R"(
local db = taskphase.store.open(arg.db)
local run = db:new_run{name = "long"}
for i = 0, 4 do run:log(i, {x = i}) end
run:checkpoint(4, "state-at-4")
print("ready") io.stdout:flush()
while true do end
)");
  Process p({test::taskphase_bin(), "run", first, "db=" + db_path}, dir, "", {}, "first");
  ASSERT_TRUE(p.wait_for_output([](const std::string& o) { return o.find("ready") != o.npos; }))
      << p.err();
  p.signal(SIGINT);
  const auto r1 = p.wait();
  EXPECT_EQ(r1.exit_code, 130) << r1.err;
  EXPECT_NE(r1.err.find("interrupted"), std::string::npos) << r1.err;

  const std::string second = dir.write("second.lua", R"(
local db = taskphase.store.open(arg.db)
local before = db:query("SELECT status FROM runs WHERE id = 1")[1].status
local run = db:resume(1)
local iter, blob = run:latest_checkpoint()
assert(iter == 4 and blob == "state-at-4", "checkpoint not restored")
for i = iter + 1, 7 do run:log(i, {x = i}) end
run:finish()
print(before, run.status, #db:query("SELECT * FROM metrics WHERE run = 1"))
)");
  const auto r2 = test::run_taskphase(dir, {"run", second, "db=" + db_path});
  EXPECT_EQ(r2.exit_code, 0) << r2.err;
  EXPECT_EQ(r2.out, "interrupted\tfinished\t8\n");
}

}  // namespace
}  // namespace tp::store
