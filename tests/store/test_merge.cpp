// Merging results databases: id remapping, experiments by name, idempotence, updates of a run
// that went on, and refusals (missing, foreign, other schema, locked) that leave the output as it
// was.
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>

#include "store/merge.h"
#include "store/results_store.h"
#include "tests/shell/run_process.h"

namespace tp::store {
namespace {

using test::TempDir;
namespace fs = std::filesystem;

int64_t scalar(Database& db, const std::string& sql) {
  auto st = db.prepare(sql);
  EXPECT_TRUE(st.step()) << sql;
  return st.integer(0);
}

// Every row of the database with ids replaced by what identifies them, sorted: equal for two
// databases holding the same runs whatever their ids.
std::vector<std::string> content(const std::string& path) {
  Database db(path, true);
  const char* queries[] = {
      "SELECT 'run', coalesce(e.name, ''), r.name, r.domain, r.algorithm, r.seed, r.config, "
      "r.status, coalesce(r.error, ''), r.started_at FROM runs r LEFT JOIN experiments e ON e.id "
      "= r.experiment",
      "SELECT 'phase', r.name, r.seed, p.idx, p.beta, p.first_iter, coalesce(p.last_iter, -1) FROM "
      "phases p JOIN runs r ON r.id = p.run",
      "SELECT 'metric', r.name, r.seed, m.iter, m.key, printf('%.17g', m.value), m.env_steps FROM "
      "metrics m JOIN runs r ON r.id = m.run",
      "SELECT 'episode', r.name, r.seed, x.iter, x.instance, x.ret, x.length, x.info FROM episodes "
      "x JOIN runs r ON r.id = x.run",
      "SELECT 'checkpoint', r.name, r.seed, c.iter, hex(c.blob) FROM checkpoints c JOIN runs r ON "
      "r.id = c.run",
      "SELECT 'experiment', name FROM experiments"};
  std::vector<std::string> rows;
  for (const char* q : queries) {
    auto st = db.prepare(q);
    while (st.step()) {
      std::string row;
      for (int i = 0; i < st.columns(); ++i) row += to_text(st.value(i)) + "|";
      rows.push_back(row);
    }
  }
  std::sort(rows.begin(), rows.end());
  return rows;
}

// A run with two phases, metrics over `iters` iterations, episodes and a checkpoint.
int64_t add_run(ResultsStore& s, const std::string& name, int64_t seed, const std::string& exp,
                int iters = 3, bool finish = true) {
  RunInfo info;
  info.name = name;
  info.domain = "tank";
  info.algorithm = "temporal";
  info.seed = seed;
  info.experiment = exp;
  info.config_json = "{\"seed\":" + std::to_string(seed) + "}";
  const int64_t run = s.new_run(info);
  s.phase(run, 0.1, 0);
  for (int i = 0; i < iters; ++i) {
    if (i == 2) s.phase(run, 0.2, i);
    Episode e;
    e.instance = i;
    e.ret = 0.5 * i + static_cast<double>(seed);
    e.length = 10 + i;
    e.success = i % 2 == 0;
    s.log(run, i, {{"loss", 1.0 / (i + 1)}, {"beta", 0.1}}, {100 * (i + 1), 0.5 * i}, {e, e});
  }
  s.checkpoint(run, iters - 1, std::string("blob\0of ", 8) + name);
  if (finish) s.end_run(run, "finished");
  return run;
}

TEST(Merge, RemapsIdsAndMergesExperimentsByName) {
  TempDir dir;
  const std::string a = dir.file("a.db"), b = dir.file("b.db"), out = dir.file("out.db");
  {
    ResultsStore s(a);
    add_run(s, "a1", 1, "shared");
    add_run(s, "a2", 2, "only-a");
  }
  {
    ResultsStore s(b);
    // Ids 1 and 2 again, and a different experiment id for "shared" (created second here).
    add_run(s, "b1", 3, "only-b");
    add_run(s, "b2", 4, "shared");
  }
  const MergeReport r = merge_databases(out, {a, b});
  ASSERT_EQ(r.inputs.size(), 2u);
  EXPECT_EQ(r.inputs[0].runs_added, 2);
  EXPECT_EQ(r.inputs[1].runs_added, 2);
  EXPECT_EQ(r.inputs[0].experiments_added, 2);
  EXPECT_EQ(r.inputs[1].experiments_added, 1);  // "shared" exists already
  EXPECT_EQ(r.runs_total, 4);

  Database db(out, true);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM runs"), 4);
  EXPECT_EQ(scalar(db, "SELECT count(DISTINCT id) FROM runs"), 4);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM experiments"), 3);
  EXPECT_EQ(scalar(db,
                   "SELECT count(*) FROM runs r JOIN experiments e ON e.id = r.experiment "
                   "WHERE e.name = 'shared'"),
            2);
  // Every row follows its run to its new id: b's runs are 3 and 4 now.
  EXPECT_EQ(scalar(db, "SELECT id FROM runs WHERE name = 'b2'"), 4);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM metrics WHERE run = 4"), 6);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM episodes WHERE run = 4"), 6);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM phases WHERE run = 4"), 2);
  EXPECT_EQ(scalar(db, "SELECT count(*) FROM checkpoints WHERE run = 4"), 1);
  EXPECT_EQ(scalar(db,
                   "SELECT count(*) FROM episodes e JOIN runs r ON r.id = e.run "
                   "WHERE e.ret <> 0.5 * e.iter + r.seed"),
            0);
  // Both inputs' rows, each once, with the one experiment both have counted once.
  auto expected = content(a);
  const auto cb = content(b);
  expected.insert(expected.end(), cb.begin(), cb.end());
  std::sort(expected.begin(), expected.end());
  const auto shared = std::find(expected.begin(), expected.end(), "experiment|shared|");
  ASSERT_NE(shared, expected.end());
  expected.erase(shared);
  EXPECT_EQ(content(out), expected);
}

TEST(Merge, MergingTheSameInputTwiceAddsNothing) {
  TempDir dir;
  const std::string a = dir.file("a.db"), out = dir.file("out.db");
  {
    ResultsStore s(a);
    add_run(s, "x", 1, "e");
    add_run(s, "x", 1, "e");  // same name and seed: told apart by their start times
  }
  merge_databases(out, {a});
  const auto once = content(out);
  const MergeReport again = merge_databases(out, {a, a});
  EXPECT_EQ(again.inputs[0].runs_added, 0);
  EXPECT_EQ(again.inputs[0].runs_unchanged, 2);
  EXPECT_EQ(again.inputs[1].runs_unchanged, 2);
  EXPECT_EQ(again.inputs[0].rows + again.inputs[1].rows, 0);
  EXPECT_EQ(again.runs_total, 2);
  EXPECT_EQ(content(out), once);
}

TEST(Merge, ARunThatWentOnReplacesItsEarlierCopy) {
  TempDir dir;
  const std::string a = dir.file("a.db"), snapshot = dir.file("snapshot.db"),
                    out = dir.file("out.db");
  int64_t run = 0;
  {
    ResultsStore s(a);
    run = add_run(s, "long", 5, "e", 2, /*finish=*/false);
    s.end_run(run, "interrupted", "killed");
  }
  fs::copy_file(a, snapshot);
  merge_databases(out, {a});
  {
    ResultsStore s(a);
    s.resume(run);
    s.log(run, 2, {{"loss", 0.25}}, {300, 1.0});
    s.end_run(run, "finished");
  }
  const MergeReport r = merge_databases(out, {a});
  EXPECT_EQ(r.inputs[0].runs_updated, 1);
  EXPECT_EQ(r.runs_total, 1);
  EXPECT_EQ(content(out), content(a));
  // An older snapshot does not undo the finished run.
  const MergeReport old = merge_databases(out, {snapshot});
  EXPECT_EQ(old.inputs[0].runs_kept, 1);
  EXPECT_EQ(content(out), content(a));
}

TEST(Merge, RefusesAnotherSchemaVersionAndLeavesTheOutputAsItWas) {
  TempDir dir;
  const std::string a = dir.file("a.db"), future = dir.file("future.db"), out = dir.file("out.db");
  {
    ResultsStore s(a);
    add_run(s, "a", 1, "e");
  }
  {
    ResultsStore s(future);
    add_run(s, "f", 2, "e");
    s.db().exec("PRAGMA user_version = " + std::to_string(schema_version() + 1));
  }
  merge_databases(out, {a});
  const auto before = content(out);
  try {
    merge_databases(out, {a, future});
    FAIL() << "a database of another schema version was merged";
  } catch (const MergeError& e) {
    EXPECT_NE(std::string(e.what()).find("future.db has schema version " +
                                         std::to_string(schema_version() + 1)),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(content(out), before);
  // A new output is not even created.
  EXPECT_THROW(merge_databases(dir.file("new.db"), {future}), MergeError);
  EXPECT_FALSE(fs::exists(dir.file("new.db")));
}

TEST(Merge, BadInputsAreClearErrorsAndChangeNothing) {
  TempDir dir;
  const std::string a = dir.file("a.db"), out = dir.file("out.db");
  {
    ResultsStore s(a);
    add_run(s, "a", 1, "e");
  }
  const std::string text = dir.write("notes.txt", "this is not a database, only some text\n");
  {
    Database other(dir.file("other.db"));
    other.exec("CREATE TABLE t(x)");
  }
  auto message = [&](const std::vector<std::string>& inputs, const std::string& out_path) {
    try {
      merge_databases(out_path, inputs);
    } catch (const MergeError& e) {
      return std::string(e.what());
    }
    return std::string("(merged)");
  };
  EXPECT_EQ(message({a, dir.file("missing.db")}, out), dir.file("missing.db") + ": no such file");
  EXPECT_EQ(message({text}, out), text + " is not an SQLite database");
  EXPECT_EQ(message({dir.file("other.db")}, out),
            dir.file("other.db") +
                " is not a taskphase results database (it has no table "
                "'experiments')");
  EXPECT_EQ(message({a}, dir.file("other.db")),
            dir.file("other.db") +
                " is not a taskphase results database (it has no table "
                "'experiments')");
  EXPECT_FALSE(fs::exists(out));
  merge_databases(out, {a});
  EXPECT_NE(message({out}, out).find("is the output database itself"), std::string::npos);
  EXPECT_EQ(message({}, out), "nothing to merge: no input database given");
}

TEST(Merge, ALockedOutputIsAnErrorAndStaysAsItWas) {
  TempDir dir;
  const std::string a = dir.file("a.db"), b = dir.file("b.db"), out = dir.file("out.db");
  {
    ResultsStore s(a);
    add_run(s, "a", 1, "e");
  }
  {
    ResultsStore s(b);
    add_run(s, "b", 2, "e");
  }
  merge_databases(out, {a});
  const auto before = content(out);
  Database writer(out);
  writer.exec("BEGIN IMMEDIATE");  // another process in the middle of writing
  try {
    merge_databases(out, {b}, MergeOptions{.busy_timeout_ms = 100});
    FAIL() << "merged into a locked database";
  } catch (const MergeError& e) {
    EXPECT_NE(std::string(e.what()).find("cannot write " + out), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("locked"), std::string::npos) << e.what();
  }
  writer.exec("ROLLBACK");
  EXPECT_EQ(content(out), before);
}

TEST(Merge, TheCommandReportsAndRefuses) {
  TempDir dir;
  const std::string a = dir.file("a.db"), out = dir.file("out.db");
  {
    ResultsStore s(a);
    add_run(s, "a", 1, "e");
    add_run(s, "b", 2, "e");
  }
  auto r = test::run_taskphase(dir, {"merge", out, a});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(a + ": 2 runs added, 0 updated, 0 unchanged"), std::string::npos) << r.out;
  r = test::run_taskphase(dir, {"merge", out, a});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_NE(r.out.find(a + ": 0 runs added, 0 updated, 2 unchanged"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find(out + ": 2 runs"), std::string::npos) << r.out;
  r = test::run_taskphase(dir, {"merge", out, dir.file("nope.db")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find(dir.file("nope.db") + ": no such file; " + out + " was not changed"),
            std::string::npos)
      << r.err;
  r = test::run_taskphase(dir, {"merge", out});
  EXPECT_EQ(r.exit_code, 2);
}

}  // namespace
}  // namespace tp::store
