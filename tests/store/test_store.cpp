// Results store through its C++ API: schema, run round trip, views, example queries, recovery.
#include <gtest/gtest.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <memory>
#include <set>
#include <thread>

#include "store/results_store.h"
#include "tests/shell/run_process.h"

namespace tp::store {
namespace {

using test::TempDir;

int64_t scalar_int(Database& db, const std::string& sql) {
  auto st = db.prepare(sql);
  EXPECT_TRUE(st.step()) << sql;
  return st.integer(0);
}

std::string scalar_text(Database& db, const std::string& sql) {
  auto st = db.prepare(sql);
  EXPECT_TRUE(st.step()) << sql;
  return st.text(0);
}

// A run with two phases, metrics, episodes and a checkpoint.
int64_t make_sample_run(ResultsStore& s, const std::string& name = "sample", int64_t seed = 7) {
  RunInfo info;
  info.name = name;
  info.domain = "tank";
  info.algorithm = "ppo";
  info.seed = seed;
  info.experiment = "exp";
  info.config_json = R"({"lr":0.0003,"n":16})";
  const int64_t run = s.new_run(info);
  // Phases 0.25 (iterations 0-2), 0.5 (3-4), 1 (5). The metrics include those the example
  // queries ask about (eval_score, demo_level), so every query has rows to return.
  s.phase(run, 0.25, 0);
  for (int64_t it = 0; it < 6; ++it) {
    if (it == 3) s.phase(run, 0.5, 3);
    if (it == 5) s.phase(run, 1.0, 5);
    std::vector<Episode> eps;
    Episode e;
    e.ret = static_cast<double>(it);
    e.length = 10 + it;
    e.success = (it % 2) == 1;
    e.score = 100.0 * static_cast<double>(it);
    e.info_json = R"({"kills":2})";
    eps.push_back(e);
    std::vector<std::pair<std::string, double>> metrics = {
        {"loss", 1.0 / static_cast<double>(it + 1)},
        {"return", static_cast<double>(it)},
        {"eval_score", static_cast<double>(it)}};
    if (it == 0) metrics.emplace_back("demo_level", 2.0);
    s.log(run, it, metrics, {.env_steps = (it + 1) * 100, .wall_s = 0.5 * static_cast<double>(it)},
          eps);
  }
  s.checkpoint(run, 4, std::string("state\0bytes", 11));
  s.checkpoint(run, 5, "later");
  return run;
}

TEST(StoreSchema, CreatesTablesViewsAndWal) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  {
    ResultsStore s(path);
    Database& db = s.db();
    std::set<std::string> names;
    auto st = db.prepare("SELECT name FROM sqlite_master WHERE type IN ('table', 'view')");
    while (st.step()) names.insert(st.text(0));
    for (const char* n :
         {"experiments", "runs", "phases", "metrics", "episodes", "checkpoints", "v_runs",
          "v_latest_metrics", "v_curve", "v_phase_summary", "v_episode_stats"}) {
      EXPECT_TRUE(names.count(n)) << n;
    }
    EXPECT_EQ(scalar_text(db, "PRAGMA journal_mode"), "wal");
    EXPECT_EQ(scalar_int(db, "PRAGMA user_version"), 1);
    EXPECT_EQ(scalar_int(db, "PRAGMA foreign_keys"), 1);
    make_sample_run(s);
  }
  // Reopening applies the schema again without touching the data.
  ResultsStore again(path);
  EXPECT_EQ(scalar_int(again.db(), "SELECT count(*) FROM runs"), 1);
  EXPECT_EQ(scalar_int(again.db(), "SELECT count(*) FROM metrics"), 19);
  EXPECT_EQ(scalar_text(again.db(), "PRAGMA integrity_check"), "ok");
}

TEST(StoreSchema, RefusesANewerSchema) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  {
    Database db(path);
    db.exec("PRAGMA user_version = 99");
  }
  try {
    ResultsStore s(path);
    FAIL() << "a newer schema must be refused";
  } catch (const SqlError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 99"), std::string::npos) << e.what();
  }
}

TEST(StoreRun, FullRoundTrip) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  const int64_t run = make_sample_run(s);
  Database& db = s.db();

  auto r = db.prepare(
      "SELECT runs.name, domain, algorithm, seed, json_extract(config, '$.lr'), code_version, "
      "host, "
      "pid, status, e.name FROM runs JOIN experiments e ON e.id = runs.experiment WHERE runs.id = "
      "?1");
  r.bind(1, run);
  ASSERT_TRUE(r.step());
  EXPECT_EQ(r.text(0), "sample");
  EXPECT_EQ(r.text(1), "tank");
  EXPECT_EQ(r.text(2), "ppo");
  EXPECT_EQ(r.integer(3), 7);
  EXPECT_DOUBLE_EQ(r.real(4), 0.0003);
  EXPECT_EQ(r.text(5), code_version());
  EXPECT_EQ(r.text(6), host_name());
  EXPECT_EQ(r.integer(7), getpid());
  EXPECT_EQ(r.text(8), "running");
  EXPECT_EQ(r.text(9), "exp");
  r.reset();

  auto m = db.prepare(
      "SELECT iter, env_steps, wall_s, value FROM metrics WHERE run = ?1 AND "
      "key = 'loss' ORDER BY iter");
  m.bind(1, run);
  for (int64_t it = 0; it < 6; ++it) {
    ASSERT_TRUE(m.step());
    EXPECT_EQ(m.integer(0), it);
    EXPECT_EQ(m.integer(1), (it + 1) * 100);
    EXPECT_DOUBLE_EQ(m.real(2), 0.5 * static_cast<double>(it));
    EXPECT_DOUBLE_EQ(m.real(3), 1.0 / static_cast<double>(it + 1));
  }
  EXPECT_FALSE(m.step());
  m.reset();

  EXPECT_EQ(scalar_int(db, "SELECT count(*) FROM episodes WHERE success = 1"), 3);
  EXPECT_EQ(scalar_int(db, "SELECT sum(json_extract(info, '$.kills')) FROM episodes"), 12);
  EXPECT_EQ(scalar_int(db, "SELECT last_iter FROM phases WHERE idx = 0"), 2);
  EXPECT_EQ(scalar_int(db, "SELECT last_iter FROM phases WHERE idx = 1"), 4);
  EXPECT_EQ(scalar_int(db, "SELECT last_iter FROM phases WHERE idx = 2"), 5);

  const auto cp = s.latest_checkpoint(run);
  ASSERT_TRUE(cp.has_value());
  EXPECT_EQ(cp->iter, 5);
  EXPECT_EQ(cp->blob, "later");
  EXPECT_EQ(s.next_iter(run), 6);
  // At or before an iteration: the latest such one, none before the first.
  EXPECT_EQ(s.latest_checkpoint(run, 4)->iter, 4);
  EXPECT_EQ(s.latest_checkpoint(run, 4)->blob, std::string("state\0bytes", 11));
  EXPECT_EQ(s.latest_checkpoint(run, 5)->iter, 5);
  EXPECT_EQ(s.latest_checkpoint(run, 99)->iter, 5);
  EXPECT_FALSE(s.latest_checkpoint(run, 3).has_value());

  // Logging an iteration again replaces its values instead of duplicating them.
  s.log(run, 5, {{"loss", 42.0}}, {});
  EXPECT_EQ(scalar_int(db, "SELECT count(*) FROM metrics WHERE iter = 5 AND key = 'loss'"), 1);
  EXPECT_EQ(scalar_int(db, "SELECT value FROM metrics WHERE iter = 5 AND key = 'loss'"), 42);

  // NaN is stored as NULL, not as a number that compares strangely.
  s.log(run, 6, {{"loss", std::nan("")}}, {});
  EXPECT_EQ(scalar_int(db, "SELECT value IS NULL FROM metrics WHERE iter = 6"), 1);

  s.end_run(run, "finished");
  EXPECT_EQ(s.status(run), "finished");
  EXPECT_EQ(scalar_int(db, "SELECT ended_at IS NOT NULL FROM runs"), 1);
}

// Checkpoints are stored in the checksummed envelope: a damaged blob is refused with the run and
// iteration named; a blob stored before the envelope existed is returned as it is.
TEST(StoreRun, ACheckpointThatReplacesOlderOnesLeavesOnlyItself) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  const int64_t run = make_sample_run(s);  // has a checkpoint at iteration 5
  const int64_t other = make_sample_run(s, "other", 2);
  s.checkpoint(other, 6, "other run");
  s.checkpoint(run, 7, "seven");  // kept alongside: older ones stay unless asked
  s.checkpoint(run, 9, "nine", true);
  Database& db = s.db();
  EXPECT_EQ(scalar_int(db, "SELECT count(*) FROM checkpoints WHERE run = 1"), 1);
  EXPECT_EQ(scalar_int(db, "SELECT iter FROM checkpoints WHERE run = 1"), 9);
  EXPECT_EQ(s.latest_checkpoint(run)->blob, "nine");
  // Another run's checkpoints are not touched.
  EXPECT_EQ(s.latest_checkpoint(other)->blob, "other run");
}

TEST(StoreRun, DamagedCheckpointIsRefusedAndAnOldUnsealedOneStillLoads) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  const int64_t run = make_sample_run(s);
  Database& db = s.db();
  EXPECT_EQ(
      scalar_int(db,
                 "SELECT hex(substr(blob, 1, 7)) = hex('TPSEAL1') FROM checkpoints WHERE iter = 5"),
      1);
  // One byte of the content changed in place (the length stays).
  db.exec(
      "UPDATE checkpoints SET blob = CAST(substr(blob, 1, 25) || X'00' || substr(blob, 27) AS "
      "BLOB) "
      "WHERE iter = 5");
  try {
    s.latest_checkpoint(run);
    FAIL() << "a damaged checkpoint must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("the checkpoint of run 1 at iteration 5 is damaged"),
              std::string::npos)
        << e.what();
  }
  // Stored as text instead of a blob: the same bytes, the same check.
  db.exec("UPDATE checkpoints SET blob = CAST(blob AS TEXT) WHERE iter = 5");
  EXPECT_THROW(s.latest_checkpoint(run), std::runtime_error);
  db.exec("UPDATE checkpoints SET blob = 42 WHERE iter = 5");
  try {
    s.latest_checkpoint(run);
    FAIL() << "a number where the blob should be must be refused";
  } catch (const std::runtime_error& e) {
    EXPECT_NE(std::string(e.what()).find("is not a blob"), std::string::npos) << e.what();
  }
  db.exec("UPDATE checkpoints SET blob = CAST('written before checksums' AS BLOB) WHERE iter = 5");
  const auto cp = s.latest_checkpoint(run);
  ASSERT_TRUE(cp.has_value());
  EXPECT_EQ(cp->blob, "written before checksums");
}

TEST(StoreRun, RejectsBadInput) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  RunInfo info;
  EXPECT_THROW(s.new_run(info), SqlError);  // empty name
  info.name = "x";
  info.config_json = "{not json";
  EXPECT_THROW(s.new_run(info), SqlError);
  info.config_json = "{}";
  const int64_t run = s.new_run(info);
  EXPECT_THROW(s.log(run + 1, 0, {{"a", 1.0}}, {}), SqlError);
  EXPECT_THROW(s.end_run(run, "done"), SqlError);
  EXPECT_THROW(s.phase(run, std::nan(""), 0), SqlError);
  s.phase(run, 0.5, 10);
  EXPECT_THROW(s.phase(run, 0.6, 5), SqlError);  // phases go forward
  Episode bad;
  bad.ret = INFINITY;
  EXPECT_THROW(s.episodes(run, 0, {bad}), SqlError);
  // A failed write leaves nothing behind.
  EXPECT_EQ(scalar_int(s.db(), "SELECT count(*) FROM episodes"), 0);
  EXPECT_EQ(scalar_int(s.db(), "SELECT count(*) FROM runs"), 1);
}

TEST(StoreViews, AnswerTheCommonQuestions) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  const int64_t a = make_sample_run(s, "a", 1);
  const int64_t b = make_sample_run(s, "b", 2);
  s.log(b, 6, {{"return", 10.0}}, {.env_steps = 700});
  Database& db = s.db();

  auto latest = db.prepare(
      "SELECT run, iter, value FROM v_latest_metrics WHERE key = 'return' "
      "ORDER BY run");
  ASSERT_TRUE(latest.step());
  EXPECT_EQ(latest.integer(0), a);
  EXPECT_EQ(latest.integer(1), 5);
  EXPECT_DOUBLE_EQ(latest.real(2), 5.0);
  ASSERT_TRUE(latest.step());
  EXPECT_EQ(latest.integer(0), b);
  EXPECT_EQ(latest.integer(1), 6);
  EXPECT_DOUBLE_EQ(latest.real(2), 10.0);
  EXPECT_FALSE(latest.step());
  latest.reset();

  auto curve = db.prepare(
      "SELECT iter, env_steps, value FROM v_curve WHERE run = ?1 AND key = "
      "'loss' ORDER BY iter");
  curve.bind(1, a);
  int n = 0;
  while (curve.step()) {
    EXPECT_EQ(curve.integer(0), n);
    EXPECT_EQ(curve.integer(1), (n + 1) * 100);
    ++n;
  }
  EXPECT_EQ(n, 6);
  curve.reset();

  auto ph = db.prepare(
      "SELECT idx, beta, first_iter, last_iter, iters, episodes, mean_return, "
      "success_rate FROM v_phase_summary WHERE run = ?1 ORDER BY idx");
  ph.bind(1, a);
  ASSERT_TRUE(ph.step());
  EXPECT_EQ(ph.integer(0), 0);
  EXPECT_DOUBLE_EQ(ph.real(1), 0.25);
  EXPECT_EQ(ph.integer(2), 0);
  EXPECT_EQ(ph.integer(3), 2);
  EXPECT_EQ(ph.integer(4), 3);
  EXPECT_EQ(ph.integer(5), 3);
  EXPECT_DOUBLE_EQ(ph.real(6), 1.0);          // returns 0, 1, 2
  EXPECT_NEAR(ph.real(7), 1.0 / 3.0, 1e-12);  // success at iteration 1 only
  ASSERT_TRUE(ph.step());
  EXPECT_EQ(ph.integer(0), 1);
  EXPECT_DOUBLE_EQ(ph.real(1), 0.5);
  EXPECT_EQ(ph.integer(2), 3);
  EXPECT_EQ(ph.integer(3), 4);
  EXPECT_DOUBLE_EQ(ph.real(6), 3.5);  // returns 3, 4
  ASSERT_TRUE(ph.step());
  EXPECT_DOUBLE_EQ(ph.real(1), 1.0);
  EXPECT_EQ(ph.integer(4), 1);
  EXPECT_FALSE(ph.step());
  ph.reset();

  auto runs = db.prepare("SELECT name, last_iter, env_steps, experiment FROM v_runs ORDER BY id");
  ASSERT_TRUE(runs.step());
  EXPECT_EQ(runs.text(0), "a");
  EXPECT_EQ(runs.integer(1), 5);
  EXPECT_EQ(runs.integer(2), 600);
  EXPECT_EQ(runs.text(3), "exp");
  runs.reset();
}

// Every file in data/sql/queries runs against a real database and returns exactly the rows
// worked out by hand from the sample runs.
TEST(StoreQueries, ExampleQueriesRun) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  const int64_t a = make_sample_run(s, "a", 1);
  make_sample_run(s, "b", 2);
  s.end_run(a, "finished");
  const std::map<std::string, SqlValue> params = {{":run", SqlValue{a}},
                                                  {":key", SqlValue{std::string("return")}}};
  // Run a finished, run b still running (owned by this process), both with 6 iterations:
  // return = eval_score = iter, env_steps = 100 (iter + 1), wall_s = iter / 2, demo_level 2 at
  // iteration 0, phases 0.25 (0-2), 0.5 (3-4), 1 (5), one episode per iteration (ret iter,
  // length 10 + iter, success on odd iterations), checkpoints at 4 and 5.
  const std::string me = host_name() + "," + std::to_string(getpid());
  const std::map<std::string, std::string> expected = {
      {"beta_one_reached.sql",
       "run,domain,algorithm,seed,iter,env_steps,wall_s,max_beta\n"
       "1,tank,ppo,1,5,600,2.5,1\n2,tank,ppo,2,5,600,2.5,1\n"},
      {"episode_stats.sql",
       "iter,phase,beta,episodes,mean_return,mean_length,success_rate\n"
       "0,0,0.25,1,0,10,0\n1,0,0.25,1,1,11,1\n2,0,0.25,1,2,12,0\n3,1,0.5,1,3,13,1\n"
       "4,1,0.5,1,4,14,0\n5,2,1,1,5,15,1\n"},
      {"eval_by_beta.sql",
       "run,domain,algorithm,seed,phase,beta,first_iter,last_iter,evaluations,eval_mean,"
       "eval_best\n"
       "1,tank,ppo,1,0,0.25,0,2,3,1,2\n1,tank,ppo,1,1,0.5,3,4,2,3.5,4\n"
       "1,tank,ppo,1,2,1,5,5,1,5,5\n2,tank,ppo,2,0,0.25,0,2,3,1,2\n"
       "2,tank,ppo,2,1,0.5,3,4,2,3.5,4\n2,tank,ppo,2,2,1,5,5,1,5,5\n"},
      {"final_eval_by_method.sql",
       "domain,algorithm,seeds,eval_mean,eval_std,demonstrator,env_steps\n"
       "tank,ppo,2,5,0,2,600\n"},
      // Finished runs only: a alone.
      {"final_metric_by_config.sql",
       "experiment,domain,algorithm,seeds,mean,std,min,max\nexp,tank,ppo,1,5,0,5,5\n"},
      {"learning_curve.sql",
       "iter,env_steps,wall_s,value\n0,100,0,0\n1,200,0.5,1\n2,300,1,2\n3,400,1.5,3\n"
       "4,500,2,4\n5,600,2.5,5\n"},
      {"metric_keys.sql",
       "run,key,iters,first_iter,last_iter,last_value\n"
       "1,demo_level,1,0,0,2\n1,eval_score,6,0,5,5\n1,loss,6,0,5,0.1666666667\n"
       "1,return,6,0,5,5\n2,demo_level,1,0,0,2\n2,eval_score,6,0,5,5\n"
       "2,loss,6,0,5,0.1666666667\n2,return,6,0,5,5\n"},
      {"phase_summary.sql",
       "idx,beta,first_iter,last_iter,iters,episodes,mean_return,success_rate\n"
       "0,0.25,0,2,3,3,1,0.3333\n1,0.5,3,4,2,2,3.5,0.5\n2,1,5,5,1,1,5,1\n"},
      // No beta, train_score_300 or final_eval_score metrics in the sample; wall_s is rounded.
      {"phasing_summary.sql",
       "run,name,algorithm,seed,max_beta,steps_to_beta_1,train_score_300,last_eval,"
       "final_eval_20480,final_eval_se,final_sampled_20480,final_sampled_se,env_steps,wall_s,"
       "status\n"
       "1,a,ppo,1,NULL,NULL,NULL,5,NULL,NULL,NULL,NULL,600,3,finished\n"
       "2,b,ppo,2,NULL,NULL,NULL,5,NULL,NULL,NULL,NULL,600,3,running\n"},
      {"runs_overview.sql",
       "id,experiment,name,domain,algorithm,seed,status,last_iter,env_steps,duration_s,error\n"
       "2,exp,b,tank,ppo,2,running,5,600,*,\n1,exp,a,tank,ppo,1,finished,5,600,*,\n"},
      // eval_score first reaches demo_level (2) at iteration 2.
      {"steps_to_demonstrator.sql",
       "run,domain,algorithm,seed,demonstrator,env_steps,iter\n"
       "1,tank,ppo,1,2,300,2\n2,tank,ppo,2,2,300,2\n"},
      {"unfinished_runs.sql",
       "id,name,status,host,pid,last_iter,checkpoint_iter,error\n2,b,running," + me +
           ",5,5,NULL\n"},
  };
  int files = 0;
  for (const auto& entry :
       std::filesystem::directory_iterator(std::string(TP_SOURCE_DIR) + "/data/sql/queries")) {
    if (entry.path().extension() != ".sql") continue;
    ++files;
    const std::string text = test::read_file(entry.path().string());
    EXPECT_EQ(text.rfind("-- ", 0), 0u) << entry.path() << " should open with a comment line";
    const auto statements = s.db().split(text);
    ASSERT_FALSE(statements.empty()) << entry.path();
    for (const auto& sql : statements) {
      Statement st = s.db().prepare(sql);
      for (int p = 1; p <= st.parameter_count(); ++p) {
        const auto it = params.find(st.parameter_name(p));
        ASSERT_NE(it, params.end())
            << entry.path() << " uses unknown parameter " << st.parameter_name(p);
        st.bind(p, it->second);
      }
      const ResultSet rs = fetch_all(st);
      EXPECT_FALSE(rs.columns.empty()) << entry.path();
      EXPECT_FALSE(rs.rows.empty()) << entry.path() << " returned no rows on the sample data";
      // The whole result, compared with the values worked out by hand from make_sample_run
      // (duration_s is wall-clock time between two timestamps, so it is only masked).
      std::string got;
      for (size_t c = 0; c < rs.columns.size(); ++c) got += (c ? "," : "") + rs.columns[c];
      got += "\n";
      for (const auto& row : rs.rows) {
        for (size_t c = 0; c < row.size(); ++c) {
          got += (c ? "," : "") + (rs.columns[c] == "duration_s" ? "*" : to_text(row[c]));
        }
        got += "\n";
      }
      const auto want = expected.find(entry.path().filename().string());
      ASSERT_NE(want, expected.end()) << entry.path() << " has no expected result in this test";
      EXPECT_EQ(got, want->second) << entry.path();
    }
  }
  EXPECT_EQ(files, static_cast<int>(expected.size()));
}

// Runs share databases: a writer waits while another connection holds the write lock (as when
// it writes a large checkpoint) and goes on once it is released; one that waits out its busy
// timeout fails with the database named and what the lock means, its table unchanged.
TEST(StoreLocking, AWriterWaitsForTheLockAndATimedOutOneSaysWhy) {
  TempDir dir;
  const std::string path = dir.file("shared.db");
  Database a(path), b(path);
  a.exec("PRAGMA journal_mode=WAL; CREATE TABLE t (x INTEGER)");
  {
    Transaction hold(a);
    a.exec("INSERT INTO t VALUES (1)");
    b.set_busy_timeout(50);
    try {
      b.exec("INSERT INTO t VALUES (2)");
      FAIL() << "wrote through another connection's write lock";
    } catch (const SqlError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(path), std::string::npos) << what;
      EXPECT_NE(what.find("locked"), std::string::npos) << what;
      EXPECT_NE(what.find("busy timeout"), std::string::npos) << what;
    }
    hold.commit();
  }
  EXPECT_EQ(scalar_int(b, "SELECT count(*) FROM t"), 1);
  // With the default timeout the second writer waits for the first to commit.
  b.set_busy_timeout(Database::kBusyTimeoutMs);
  auto hold = std::make_unique<Transaction>(a);
  a.exec("INSERT INTO t VALUES (3)");
  std::thread release([&] {
    std::this_thread::sleep_for(std::chrono::milliseconds(300));
    hold->commit();
  });
  b.exec("INSERT INTO t VALUES (4)");
  release.join();
  EXPECT_EQ(scalar_text(b, "SELECT group_concat(x) FROM (SELECT x FROM t ORDER BY rowid)"),
            "1,3,4");
}

TEST(StoreRecovery, DeadWriterIsMarkedInterruptedAndResumable) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  // A pid that certainly no longer exists: a child that has exited and been reaped.
  const pid_t child = fork();
  if (child == 0) _exit(0);
  waitpid(child, nullptr, 0);
  int64_t run = 0;
  {
    ResultsStore s(path);
    run = make_sample_run(s);
    auto st = s.db().prepare("UPDATE runs SET pid = ?1, pid_start = 0 WHERE id = ?2");
    st.bind(1, int64_t{child}).bind(2, run);
    st.run();
    EXPECT_EQ(s.status(run), "running");
  }
  ResultsStore s(path);
  EXPECT_EQ(s.recovered_runs(), 1);
  EXPECT_EQ(s.status(run), "interrupted");
  EXPECT_NE(scalar_text(s.db(), "SELECT error FROM runs").find(std::to_string(child)),
            std::string::npos);
  s.resume(run);
  EXPECT_EQ(s.status(run), "running");
  EXPECT_EQ(scalar_int(s.db(), "SELECT pid FROM runs"), getpid());
  EXPECT_EQ(scalar_int(s.db(), "SELECT error IS NULL AND ended_at IS NULL FROM runs"), 1);
  s.log(run, s.next_iter(run), {{"loss", 0.1}}, {});
  EXPECT_EQ(s.next_iter(run), 7);
  // Our own live run is not "recovered" by a second connection of the same process.
  ResultsStore other(path);
  EXPECT_EQ(other.recovered_runs(), 0);
  EXPECT_EQ(other.status(run), "running");
}

TEST(StoreRecovery, LiveWriterIsLeftAlone) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  int64_t run = 0;
  {
    ResultsStore s(path);
    run = make_sample_run(s);
    // Pretend the run belongs to our parent process (alive, not us).
    auto st = s.db().prepare("UPDATE runs SET pid = ?1, pid_start = 0 WHERE id = ?2");
    st.bind(1, int64_t{getppid()}).bind(2, run);
    st.run();
  }
  ResultsStore s(path);
  EXPECT_EQ(s.recovered_runs(), 0);
  EXPECT_EQ(s.status(run), "running");
  EXPECT_THROW(s.resume(run), SqlError);
}

// The state letter /proc/PID/stat shows for `pid` (0 if unreadable).
char proc_state(pid_t pid) {
  std::ifstream f("/proc/" + std::to_string(pid) + "/stat");
  std::string line;
  std::getline(f, line);
  const auto close = line.rfind(')');
  return close == std::string::npos || close + 2 >= line.size() ? 0 : line[close + 2];
}

TEST(StoreRecovery, ZombieWriterIsDeadAndItsRunResumable) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  // A writer killed with SIGKILL whose parent has not reaped it yet: kill(pid, 0) still succeeds.
  int gate[2];
  ASSERT_EQ(pipe(gate), 0);
  const pid_t child = fork();
  ASSERT_GE(child, 0);
  if (child == 0) {
    close(gate[1]);
    char c;
    while (read(gate[0], &c, 1) < 0) {
    }
    _exit(0);
  }
  close(gate[0]);
  const ProcessId writer = process_id(child);
  EXPECT_GT(writer.start, 0);
  EXPECT_TRUE(process_alive(writer));
  int64_t run = 0;
  {
    ResultsStore s(path);
    run = make_sample_run(s);
    auto st = s.db().prepare("UPDATE runs SET pid = ?1, pid_start = ?2 WHERE id = ?3");
    st.bind(1, int64_t{child}).bind(2, writer.start).bind(3, run);
    st.run();
    // While the writer lives, its run is left alone and cannot be taken over.
    ResultsStore other(path);
    EXPECT_EQ(other.recovered_runs(), 0);
    EXPECT_THROW(other.resume(run), SqlError);
  }
  close(gate[1]);  // the child exits and stays a zombie: nobody waits for it yet
  for (int i = 0; i < 500 && proc_state(child) != 'Z'; ++i) usleep(10000);
  ASSERT_EQ(proc_state(child), 'Z');
  ASSERT_EQ(kill(child, 0), 0) << "a zombie's pid still exists";
  EXPECT_FALSE(process_alive(writer));
  {
    ResultsStore s(path);
    EXPECT_EQ(s.recovered_runs(), 1);
    EXPECT_EQ(s.status(run), "interrupted");
    EXPECT_NO_THROW(s.resume(run));
    EXPECT_EQ(s.status(run), "running");
  }
  ASSERT_EQ(waitpid(child, nullptr, 0), child);
}

TEST(StoreRecovery, WriterPidWithAnotherStartTimeIsDead) {
  TempDir dir;
  const std::string path = dir.file("r.db");
  int64_t run = 0;
  const ProcessId parent = process_id(getppid());
  ASSERT_GT(parent.start, 0);
  {
    ResultsStore s(path);
    run = make_sample_run(s);
    // The parent is alive, but it is not the process that started this run: the pid was reused.
    auto st = s.db().prepare("UPDATE runs SET pid = ?1, pid_start = ?2 WHERE id = ?3");
    st.bind(1, parent.pid).bind(2, parent.start + 1).bind(3, run);
    st.run();
  }
  ResultsStore s(path);
  EXPECT_EQ(s.recovered_runs(), 1);
  EXPECT_EQ(s.status(run), "interrupted");
  EXPECT_NO_THROW(s.resume(run));
}

TEST(StoreRewind, RemovesWhatWasLoggedAfterTheIteration) {
  TempDir dir;
  ResultsStore s(dir.file("r.db"));
  const int64_t run = s.new_run({"rw", "tank", "ppo", 1, "{}", ""});
  s.phase(run, 0.1, 0);
  for (int64_t i = 0; i < 6; ++i) {
    if (i == 3) s.phase(run, 0.2, 3);
    if (i == 5) s.phase(run, 0.3, 5);
    Episode e;
    e.ret = 1.0 * static_cast<double>(i);
    e.length = 2;
    s.log(run, i, {{"loss", static_cast<double>(i)}}, {}, {e});
  }
  s.rewind(run, 3);
  EXPECT_EQ(s.next_iter(run), 4);
  EXPECT_EQ(scalar_int(s.db(), "SELECT max(iter) FROM metrics"), 3);
  EXPECT_EQ(scalar_int(s.db(), "SELECT count(*) FROM episodes"), 4);
  // Phases 0 (iterations 0-2) and 1 (from 3) stay; phase 1 now ends at 3; phase 2 is gone.
  EXPECT_EQ(scalar_text(s.db(),
                        "SELECT group_concat(idx || ':' || first_iter || '-' || last_iter) "
                        "FROM (SELECT * FROM phases ORDER BY idx)"),
            "0:0-2,1:3-3");
  EXPECT_THROW(s.rewind(run + 1, 0), SqlError);
}

TEST(StoreProcess, ReusedPidIsNotAlive) {
  const ProcessId me = this_process();
  EXPECT_TRUE(process_alive(me));
  EXPECT_GT(me.start, 0);
  EXPECT_FALSE(process_alive({me.pid, me.start + 12345}));
}

}  // namespace
}  // namespace tp::store
