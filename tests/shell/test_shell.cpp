// The taskphase executable end to end: scripts, errors with file:line, arguments, sql, help, runs.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include "shell/commands.h"
#include "tests/shell/run_process.h"

namespace tp::test {
namespace {

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

TEST(ShellErrors, SyntaxErrorReportsFileAndLine) {
  TempDir dir;
  const auto script = dir.write("syntax.lua", "local x = 1\nfor i = 1, 2 do\n  print(i\nend\n");
  const auto r = run_taskphase(dir, {"run", script});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "syntax.lua:4:")) << r.err;
  EXPECT_TRUE(contains(r.err, "')' expected")) << r.err;
}

TEST(ShellErrors, RuntimeErrorReportsFileLineAndTraceback) {
  TempDir dir;
  const auto script =
      dir.write("runtime.lua", "local function f(t)\n  return t.x.y\nend\n\nf({})\n");
  const auto r = run_taskphase(dir, {"run", script});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "runtime.lua:2: attempt to index a nil value")) << r.err;
  EXPECT_TRUE(contains(r.err, "stack traceback:")) << r.err;
  EXPECT_TRUE(contains(r.err, "runtime.lua:5: in main chunk")) << r.err;
}

TEST(ShellErrors, ErrorObjectsThatAreNotStrings) {
  TempDir dir;
  const auto script = dir.write("obj.lua",
                                "error(setmetatable({}, {__tostring = function() "
                                "return 'custom error' end}))\n");
  const auto r = run_taskphase(dir, {"run", script});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "custom error")) << r.err;
  const auto t = dir.write("tbl.lua", "error({code = 3})\n");
  const auto r2 = run_taskphase(dir, {"run", t});
  EXPECT_EQ(r2.exit_code, 1);
  EXPECT_TRUE(contains(r2.err, "(error object is a table value)")) << r2.err;
}

TEST(ShellErrors, CppExceptionInABindingBecomesALuaError) {
  TempDir dir;
  // The SQLite wrapper throws tp::store::SqlError; the script sees a catchable Lua error.
  const auto script = dir.write("binding.lua",
                                "local db = taskphase.store.open(arg.db)\n"
                                "local ok, msg = pcall(db.query, db, 'SELECT * FROM nope')\n"
                                "assert(not ok and msg:find('no such table: nope'), msg)\n"
                                "print('caught')\n"
                                "db:query('SELEC 1')\n");
  const auto r = run_taskphase(dir, {"run", script, "db=" + dir.file("r.db")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_EQ(r.out, "caught\n");
  EXPECT_TRUE(contains(r.err, "binding.lua:5: near \"SELEC\": syntax error")) << r.err;
  EXPECT_TRUE(contains(r.err, "in method 'query'")) << r.err;
  // Opening a directory as a database throws from the constructor.
  const auto s2 = dir.write("open.lua", "\n\ntaskphase.store.open(arg.dir)\n");
  const auto r2 = run_taskphase(dir, {"run", s2, "dir=" + dir.path.string()});
  EXPECT_EQ(r2.exit_code, 1);
  EXPECT_TRUE(contains(r2.err, "open.lua:3: ")) << r2.err;
}

TEST(ShellErrors, UnknownAndOutOfRangeOptionsAreRejectedByName) {
  TempDir dir;
  const auto typo = dir.write("typo.lua", "local p = taskphase.progress{total = 5, lable = 'x'}\n");
  auto r = run_taskphase(dir, {"run", typo});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "typo.lua:1: unknown config key 'lable' for taskphase.progress"))
      << r.err;
  EXPECT_TRUE(contains(r.err, "label")) << "the known keys are listed: " << r.err;

  const auto range = dir.write("range.lua", "taskphase.progress{total = 0}\n");
  r = run_taskphase(dir, {"run", range});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "range.lua:1:")) << r.err;
  EXPECT_TRUE(contains(r.err, "'total'")) << r.err;

  const auto run_typo = dir.write("run.lua",
                                  "local db = taskphase.store.open(arg.db)\n"
                                  "db:new_run{name = 'a', sed = 3}\n");
  r = run_taskphase(dir, {"run", run_typo, "db=" + dir.file("r.db")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "run.lua:2: unknown config key 'sed' for db:new_run")) << r.err;

  const auto log_typo = dir.write("log.lua",
                                  "local db = taskphase.store.open(arg.db)\n"
                                  "local run = db:new_run{name = 'a'}\n"
                                  "run:log(0, {x = 1}, {envsteps = 3})\n");
  r = run_taskphase(dir, {"run", log_typo, "db=" + dir.file("r.db")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "log.lua:3: unknown config key 'envsteps' for run:log")) << r.err;
}

TEST(ShellArgs, KeyValueArgumentsReachTheScript) {
  TempDir dir;
  const auto script = dir.write("args.lua",
                                "print(math.type(arg.n), arg.n, math.type(arg.lr), arg.lr)\n"
                                "print(arg.name, arg.flag, arg.ppo.clip, arg[0] ~= nil)\n"
                                "print(arg[1], select('#', ...), ...)\n");
  const auto r = run_taskphase(
      dir, {"run", script, "n=16", "lr=3e-4", "name=tank", "flag=true", "ppo.clip=0.2", "extra"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "integer\t16\tfloat\t0.0003\ntank\ttrue\t0.2\ttrue\nextra\t1\textra\n");
}

TEST(ShellArgs, BadArgumentsExitWithUsageErrors) {
  TempDir dir;
  const auto script = dir.write("ok.lua", "print('ran')\n");
  auto r = run_taskphase(dir, {"run", script, "=3"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "bad argument '=3'")) << r.err;
  r = run_taskphase(dir, {"run", script, "n=1", "n=2"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "'n' is given twice")) << r.err;
  r = run_taskphase(dir, {"run", script, "a=1", "a.b=2"});
  EXPECT_EQ(r.exit_code, 2);
  r = run_taskphase(dir, {"run"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "missing script")) << r.err;
  r = run_taskphase(dir, {"run", "--frobnicate", script});
  EXPECT_EQ(r.exit_code, 2);
  r = run_taskphase(dir, {"run", dir.file("missing.lua")});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "missing.lua")) << r.err;
  r = run_taskphase(dir, {"no-such-command"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "unknown command 'no-such-command'")) << r.err;
  EXPECT_TRUE(r.out.find("ran") == std::string::npos);
}

TEST(ShellHelp, EveryCommandDocumentsItself) {
  TempDir dir;
  const auto top = run_taskphase(dir, {"--help"});
  EXPECT_EQ(top.exit_code, 0);
  for (const tp::shell::Command* c : tp::shell::all_commands()) {
    EXPECT_TRUE(contains(top.out, c->name)) << c->name;
    std::vector<std::string> args;
    std::string word;
    for (const char* p = c->name;; ++p) {
      if (*p == ' ' || *p == '\0') {
        args.push_back(word);
        word.clear();
        if (!*p) break;
      } else {
        word += *p;
      }
    }
    args.push_back("--help");
    const auto r = run_taskphase(dir, args);
    EXPECT_EQ(r.exit_code, 0) << c->name;
    EXPECT_TRUE(contains(r.out, std::string("usage: taskphase ") + c->name)) << r.out;
    EXPECT_GT(std::string(c->help).size(), 40u) << c->name << " needs a real description";
  }
  const auto v = run_taskphase(dir, {"--version"});
  EXPECT_EQ(v.exit_code, 0);
  EXPECT_TRUE(contains(v.out, "taskphase 0.") && contains(v.out, " (commit ")) << v.out;
}

// The numbers vary; what must hold is that both workloads ran and reported a positive rate, and
// that bad options are refused before anything runs.
TEST(ShellBench, OffPolicyTimesBothWorkloadsAndRefusesBadOptions) {
  TempDir dir;
  const auto r = run_taskphase(dir, {"bench", "offpolicy", "--reps", "1", "--seconds", "0.01"});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  for (const char* name : {"taskphase_td3_update_256x256x256_b256 ",
                           "taskphase_ddpg_her_update_256x256x256_b1024_d128 "}) {
    const size_t at = r.out.find(name);
    ASSERT_NE(at, std::string::npos) << r.out;
    const size_t k = r.out.find("updates_per_s=", at);
    ASSERT_NE(k, std::string::npos) << r.out;
    EXPECT_GT(std::atof(r.out.c_str() + k + 14), 0.0) << r.out;
  }
  const auto bad = run_taskphase(dir, {"bench", "offpolicy", "--reps", "0"});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_TRUE(contains(bad.err, "--reps 0 is out of range; allowed [1, 1000]")) << bad.err;
  const auto unknown = run_taskphase(dir, {"bench", "offpolicy", "--fast"});
  EXPECT_EQ(unknown.exit_code, 2);
  EXPECT_TRUE(contains(unknown.err, "unknown option --fast")) << unknown.err;
}

TEST(ShellRuns, ScriptErrorMarksItsRunsFailed) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script = dir.write("fail.lua",
                                "local db = taskphase.store.open(arg.db)\n"
                                "local run = db:new_run{name = 'doomed'}\n"
                                "run:log(0, {x = 1})\n"
                                "local closed <close> = db:new_run{name = 'scoped'}\n"
                                "error('diverged at iteration 1')\n");
  auto r = run_taskphase(dir, {"run", script, "db=" + db});
  EXPECT_EQ(r.exit_code, 1);
  r = run_taskphase(dir, {"sql", "--csv", db, "SELECT name, status, error FROM runs ORDER BY id"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  // The error text is the message with its position, without the traceback.
  const std::string error = "fail.lua:5: diverged at iteration 1\n";
  EXPECT_TRUE(contains(r.out, "doomed,failed,/")) << r.out;
  EXPECT_TRUE(contains(r.out, "scoped,failed,/")) << r.out;
  EXPECT_EQ(std::count(r.out.begin(), r.out.end(), '\n'), 3) << r.out;
  EXPECT_TRUE(contains(r.out, error)) << r.out;

  // A clean end finishes the runs the script left open; an explicit fail keeps its message.
  const auto ok = dir.write("ok.lua",
                            "local db = taskphase.store.open(arg.db)\n"
                            "db:new_run{name = 'left-open'}\n"
                            "db:new_run{name = 'gave-up'}:fail('no progress')\n");
  r = run_taskphase(dir, {"run", ok, "db=" + db});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  r = run_taskphase(dir, {"sql", "--csv", db, "SELECT status, error FROM runs WHERE id > 2"});
  EXPECT_EQ(r.out, "status,error\nfinished,\nfailed,no progress\n");
}

TEST(ShellRuns, SigintInterruptsTheScriptAndMarksRunsInterrupted) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script = dir.write("spin.lua",
                                "local db = taskphase.store.open(arg.db)\n"
                                "local run = db:new_run{name = 'spin'}\n"
                                "run:log(0, {x = 1})\n"
                                "print('started') io.stdout:flush()\n"
                                "while true do end\n");
  Process p({taskphase_bin(), "run", script, "db=" + db}, dir, "", {}, "spin");
  ASSERT_TRUE(p.wait_for_output([](const std::string& o) { return contains(o, "started"); }));
  p.signal(SIGINT);
  const auto r = p.wait();
  EXPECT_EQ(r.exit_code, 130) << r.err;
  EXPECT_TRUE(contains(r.err, "interrupted")) << r.err;
  const auto q = run_taskphase(dir, {"sql", "--csv", db, "SELECT status FROM runs"});
  EXPECT_EQ(q.out, "status\ninterrupted\n");
}

TEST(ShellSql, TableCsvJsonAndParameters) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script = dir.write("fill.lua",
                                "local db = taskphase.store.open(arg.db)\n"
                                "local run = db:new_run{name = 'a, \"quoted\"', seed = 3}\n"
                                "for i = 0, 2 do run:log(i, {loss = 1 / (i + 1)}) end\n"
                                "run:finish()\n");
  ASSERT_EQ(run_taskphase(dir, {"run", script, "db=" + db}).exit_code, 0);

  auto r = run_taskphase(dir, {"sql", db, "SELECT iter, value FROM v_curve ORDER BY iter"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out,
            "iter  value\n"
            "----  ------------\n"
            "   0             1\n"
            "   1           0.5\n"
            "   2  0.3333333333\n"
            "(3 rows)\n");

  r = run_taskphase(dir, {"sql", "--csv", db, "SELECT name, seed, error FROM runs"});
  EXPECT_EQ(r.out, "name,seed,error\n\"a, \"\"quoted\"\"\",3,\n");

  r = run_taskphase(
      dir, {"sql", "--json", db,
            "SELECT iter, value FROM v_curve WHERE iter >= :from ORDER BY iter", "from=1"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out,
            "[{\"iter\": 1, \"value\": 0.5},\n {\"iter\": 2, \"value\": 0.33333333333333331}]\n");

  r = run_taskphase(dir, {"sql", "--csv", db, "SELECT ?1 + ?2 AS s", "2", "3"});
  EXPECT_EQ(r.out, "s\n5\n");

  r = run_taskphase(dir, {"sql", db, "SELECT * FROM nowhere"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, "no such table: nowhere")) << r.err;
  r = run_taskphase(dir, {"sql", db, "SELECT :missing"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(contains(r.err, ":missing")) << r.err;
  r = run_taskphase(dir, {"sql", dir.file("absent.db"), "SELECT 1"});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_FALSE(std::filesystem::exists(dir.file("absent.db")));
}

TEST(ShellSql, ReadOnlyUnlessWriteIsGiven) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script = dir.write("fill.lua",
                                "local db = taskphase.store.open(arg.db)\n"
                                "local run = db:new_run{name = 'a', seed = 3}\n"
                                "for i = 0, 2 do run:log(i, {loss = i}) end\n"
                                "run:finish()\n");
  ASSERT_EQ(run_taskphase(dir, {"run", script, "db=" + db}).exit_code, 0);
  const auto count = [&](const std::string& table) {
    return run_taskphase(dir, {"sql", "--csv", db, "SELECT count(*) FROM " + table}).out;
  };
  ASSERT_EQ(count("metrics"), "count(*)\n3\n");

  // Every kind of write is refused, names --write, and leaves the database as it was.
  for (const std::string q : {"DROP TABLE runs", "DELETE FROM metrics", "UPDATE runs SET seed = 4",
                              "INSERT INTO experiments(name) VALUES ('x')",
                              "PRAGMA user_version = 7", "CREATE TABLE t(x)", "VACUUM"}) {
    const auto r = run_taskphase(dir, {"sql", db, q});
    EXPECT_EQ(r.exit_code, 1) << q;
    EXPECT_TRUE(contains(r.err, "--write")) << q << ": " << r.err;
    EXPECT_TRUE(r.out.empty()) << q << ": " << r.out;
  }
  // A write after a read is refused before the read prints anything.
  auto r = run_taskphase(dir, {"sql", db, "SELECT 1; DELETE FROM metrics"});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_TRUE(r.out.empty()) << r.out;
  EXPECT_TRUE(contains(r.err, "'DELETE FROM metrics' would modify " + db)) << r.err;
  EXPECT_EQ(count("metrics"), "count(*)\n3\n");
  EXPECT_EQ(run_taskphase(dir, {"sql", "--csv", db, "SELECT seed FROM runs"}).out, "seed\n3\n");
  EXPECT_EQ(run_taskphase(dir, {"sql", "--csv", db, "PRAGMA user_version"}).out,
            "user_version\n1\n");

  // With --write the same statements run.
  r = run_taskphase(dir, {"sql", "--write", db, "DELETE FROM metrics WHERE iter > 0"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(count("metrics"), "count(*)\n1\n");
  r = run_taskphase(
      dir, {"sql", "--write", "--csv", db, "UPDATE runs SET seed = 9; SELECT seed FROM runs"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out, "seed\n9\n");
  EXPECT_TRUE(contains(run_taskphase(dir, {"sql", "--help"}).out, "--write"));
}

TEST(ShellStore, RunRewindDropsWhatFollowsTheIterationAndQueryOnlyReads) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script =
      dir.write("rewind.lua",
                "local db = taskphase.store.open(arg.db)\n"
                "local run = db:new_run{name = 'a'}\n"
                "for i = 0, 4 do run:log(i, {loss = i}, {episodes = {{ret = i, length = 1}}}) end\n"
                "run:rewind(1)\n"
                "local m = db:query('SELECT count(*) AS n, max(iter) AS last FROM metrics')[1]\n"
                "local e = db:query('SELECT count(*) AS n FROM episodes')[1]\n"
                "print(m.n, m.last, e.n)\n"
                "print(pcall(run.rewind, run, -2))\n"
                "print(pcall(db.query, db, 'DELETE FROM metrics'))\n"
                "print(#db:query('SELECT * FROM metrics'))\n"
                "run:finish()\n"
                "print(pcall(run.rewind, run, 0))\n");
  const auto r = run_taskphase(dir, {"run", script, "db=" + db});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "2\t1\t2\n")) << r.out;
  EXPECT_TRUE(contains(r.out, "false\t")) << r.out;
  EXPECT_TRUE(contains(r.out, "iteration must be >= -1 (got -2)")) << r.out;
  EXPECT_TRUE(contains(r.out, "is closed (status finished)")) << r.out;
  // db:query only reads: the DELETE is refused, naming the run's calls, and the rows stay.
  EXPECT_TRUE(contains(r.out, "db:query is read-only; change a run through its calls")) << r.out;
  EXPECT_TRUE(contains(r.out, "\n2\n")) << r.out;
}

// Episode fields beyond the known ones go into `info` sorted by name, whatever order Lua's table
// iteration takes in this process (it changes from one process to the next).
TEST(ShellStore, EpisodeInfoFieldsAreStoredSortedByName) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script = dir.write(
      "info.lua",
      "local db = taskphase.store.open(arg.db)\n"
      "local run = db:new_run{name = 'a'}\n"
      "local ep = {ret = 1, length = 2}\n"
      "for _, k in ipairs{'zeta', 'alpha', 'mid', 'beta2', 'beta10', 'Upper'} do ep[k] = #k end\n"
      "ep.flag = true\n"
      "run:log(0, {x = 0}, {episodes = {ep}})\n"
      "run:finish()\n"
      "print(db:query('SELECT info FROM episodes')[1].info)\n");
  const auto r = run_taskphase(dir, {"run", script, "db=" + db});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(
      contains(r.out, R"({"Upper":5,"alpha":5,"beta10":6,"beta2":5,"flag":true,"mid":3,"zeta":4})"))
      << r.out;
}

// CSV text with the fields of the named columns replaced by "*" (wall-clock values, pids).
std::string mask_columns(const std::string& csv, const std::vector<std::string>& names) {
  std::vector<bool> masked;
  std::string out, line;
  std::istringstream in(csv);
  bool header = true;
  while (std::getline(in, line)) {
    std::vector<std::string> fields;
    std::string f;
    std::istringstream ls(line);
    while (std::getline(ls, f, ',')) fields.push_back(f);
    if (!line.empty() && line.back() == ',') fields.emplace_back();
    for (size_t c = 0; c < fields.size(); ++c) {
      if (header) {
        masked.push_back(std::find(names.begin(), names.end(), fields[c]) != names.end());
      } else if (c < masked.size() && masked[c]) {
        fields[c] = "*";
      }
      out += (c ? "," : "") + fields[c];
    }
    out += "\n";
    header = false;
  }
  return out;
}

TEST(ShellSql, ExampleQueryFilesRunThroughTheCommand) {
  TempDir dir;
  const std::string db = dir.file("r.db");
  const auto script = dir.write(
      "fill.lua",
      "local db = taskphase.store.open(arg.db)\n"
      "for seed = 1, 2 do\n"
      "  local run = db:new_run{name = 's' .. seed, seed = seed, experiment = 'e', domain = 'd',\n"
      "                         algorithm = 'temporal'}\n"
      "  run:phase(0.5, 0)\n"
      "  for i = 0, 3 do\n"
      "    if i == 2 then run:phase(1.0) end\n"
      "    run:log(i, {ret = i * seed, eval_score = i, beta = i < 2 and 0.5 or 1,\n"
      "                demo_level = i == 0 and 1 or nil},\n"
      "            {env_steps = 10 * (i + 1), wall_s = i,\n"
      "             episodes = {{ret = i, length = 4, success = i == 3}}})\n"
      "  end\n"
      "  if seed == 1 then run:finish() else run:fail('stopped') end\n"
      "end\n");
  ASSERT_EQ(run_taskphase(dir, {"run", script, "db=" + db}).exit_code, 0);
  // Worked out from the script: run s1 finished, s2 failed ('stopped'); ret = seed * iter,
  // eval_score = iter, env_steps = 10 (iter + 1), wall_s = iter, demo_level 1 at iteration 0,
  // beta 0.5 for iterations 0-1 and 1 for 2-3, success only at iteration 3. The parameterised
  // queries are asked about run 2 and key ret.
  const std::map<std::string, std::string> expected = {
      {"beta_one_reached.sql",
       "run,domain,algorithm,seed,iter,env_steps,wall_s,max_beta\n"
       "1,d,temporal,1,2,30,2,1\n2,d,temporal,2,2,30,2,1\n"},
      {"episode_stats.sql",
       "iter,phase,beta,episodes,mean_return,mean_length,success_rate\n"
       "0,0,0.5,1,0,4,0\n1,0,0.5,1,1,4,0\n2,1,1,1,2,4,0\n3,1,1,1,3,4,1\n"},
      {"eval_by_beta.sql",
       "run,domain,algorithm,seed,phase,beta,first_iter,last_iter,evaluations,eval_mean,"
       "eval_best\n"
       "1,d,temporal,1,0,0.5,0,1,2,0.5,1\n1,d,temporal,1,1,1,2,3,2,2.5,3\n"
       "2,d,temporal,2,0,0.5,0,1,2,0.5,1\n2,d,temporal,2,1,1,2,3,2,2.5,3\n"},
      {"final_eval_by_method.sql",
       "domain,algorithm,seeds,eval_mean,eval_std,demonstrator,env_steps\n"
       "d,temporal,2,3,0,1,40\n"},
      {"final_metric_by_config.sql",
       "experiment,domain,algorithm,seeds,mean,std,min,max\ne,d,temporal,1,3,0,3,3\n"},
      {"learning_curve.sql",
       "iter,env_steps,wall_s,value\n0,10,0,0\n1,20,1,2\n2,30,2,4\n3,40,3,6\n"},
      {"metric_keys.sql",
       "run,key,iters,first_iter,last_iter,last_value\n"
       "1,beta,4,0,3,1\n1,demo_level,1,0,0,1\n1,eval_score,4,0,3,3\n1,ret,4,0,3,3\n"
       "2,beta,4,0,3,1\n2,demo_level,1,0,0,1\n2,eval_score,4,0,3,3\n2,ret,4,0,3,6\n"},
      {"phase_summary.sql",
       "idx,beta,first_iter,last_iter,iters,episodes,mean_return,success_rate\n"
       "0,0.5,0,1,2,2,0.5,0\n1,1,2,3,2,2,2.5,0.5\n"},
      {"phasing_summary.sql",
       "run,name,algorithm,seed,max_beta,steps_to_beta_1,train_score_300,last_eval,"
       "final_eval_20480,final_eval_se,final_sampled_20480,final_sampled_se,env_steps,wall_s,"
       "status\n"
       "1,s1,temporal,1,1,30,,3,,,,,40,3,finished\n2,s2,temporal,2,1,30,,3,,,,,40,3,failed\n"},
      {"runs_overview.sql",
       "id,experiment,name,domain,algorithm,seed,status,last_iter,env_steps,duration_s,error\n"
       "2,e,s2,d,temporal,2,failed,3,40,*,stopped\n1,e,s1,d,temporal,1,finished,3,40,*,\n"},
      {"steps_to_demonstrator.sql",
       "run,domain,algorithm,seed,demonstrator,env_steps,iter\n"
       "1,d,temporal,1,1,20,1\n2,d,temporal,2,1,20,1\n"},
      {"unfinished_runs.sql",
       "id,name,status,host,pid,last_iter,checkpoint_iter,error\n"
       "2,s2,failed,*,*,3,,stopped\n"},
  };
  int n = 0;
  for (const auto& e :
       std::filesystem::directory_iterator(std::string(TP_SOURCE_DIR) + "/data/sql/queries")) {
    if (e.path().extension() != ".sql") continue;
    ++n;
    const auto r =
        run_taskphase(dir, {"sql", "--csv", db, "-f", e.path().string(), "run=2", "key=ret"});
    EXPECT_EQ(r.exit_code, 0) << e.path() << ": " << r.err;
    const auto want = expected.find(e.path().filename().string());
    ASSERT_NE(want, expected.end()) << e.path() << " has no expected result in this test";
    EXPECT_EQ(mask_columns(r.out, {"duration_s", "host", "pid"}), want->second) << e.path();
  }
  EXPECT_EQ(n, static_cast<int>(expected.size()));
}

// plot --group-by: one curve per experiment or per value of a stored config key (a factorial's
// variants of one algorithm are not averaged into one band).
TEST(ShellPlot, GroupsRunsByExperimentOrByAConfigKey) {
  TempDir dir;
  const std::string db = dir.file("g.db");
  const auto script = dir.write(
      "mk.lua",
      "local db = taskphase.store.open(arg.db)\n"
      "for g = 0, 1 do for s = 1, 3 do\n"
      "  local run = db:new_run{name = 'r' .. g .. s, domain = 'tank', algorithm = 'temporal',\n"
      "    seed = s, experiment = g == 0 and 'noguide' or 'guide',\n"
      "    config = {ppo = {guide_coef = g}, seed = s}}\n"
      "  for i = 0, 4 do run:log(i, {eval_score = i * g + s, beta = i / 4}, {env_steps = i}) end\n"
      "  run:log(4 + s, {sealed_score = g}, {env_steps = 4 + s})\n"
      "  run:finish()\n"
      "end end\n");
  ASSERT_EQ(run_taskphase(dir, {"run", script, "db=" + db}).exit_code, 0);
  auto r =
      run_taskphase(dir, {"plot", db, "--group-by", "ppo.guide_coef", "-o", dir.file("a.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "tank: ppo.guide_coef=0 (3 runs), ppo.guide_coef=1 (3 runs)"))
      << r.out;
  EXPECT_TRUE(std::filesystem::file_size(dir.file("a.png")) > 1000);
  r = run_taskphase(dir, {"plot", db, "--group-by", "experiment", "-o", dir.file("b.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "tank: guide (3 runs), noguide (3 runs)")) << r.out;
  r = run_taskphase(dir, {"plot", db, "-o", dir.file("c.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "tank: temporal (6 runs)")) << r.out;
  // A metric logged once per run (at each run's own iteration) is drawn as a point with error bars.
  r = run_taskphase(dir, {"plot", db, "--group-by", "experiment", "--metric", "sealed_score", "-o",
                          dir.file("s.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "tank: guide (3 runs), noguide (3 runs)")) << r.out;
  EXPECT_TRUE(std::filesystem::file_size(dir.file("s.png")) > 1000);
  // A key no run has is one group of its own; a key with a quote is refused.
  r = run_taskphase(dir, {"plot", db, "--group-by", "airl.lr", "-o", dir.file("d.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "tank: airl.lr=(unset) (6 runs)")) << r.out;
  r = run_taskphase(dir, {"plot", db, "--group-by", "a'b", "-o", dir.file("e.png")});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(contains(r.err, "--group-by takes algorithm | experiment | name")) << r.err;
  EXPECT_FALSE(std::filesystem::exists(dir.file("e.png")));
}

// The demonstrator's level is a score: its line is drawn beside score metrics only, so an entropy
// plot does not carry a "demonstrator" line on its axis; --demo-key none hides it everywhere.
TEST(ShellPlot, DrawsTheDemonstratorsLevelBesideScoresOnly) {
  TempDir dir;
  const std::string db = dir.file("d.db");
  const auto script = dir.write(
      "mk.lua",
      "local db = taskphase.store.open(arg.db)\n"
      "for s = 1, 2 do\n"
      "  local run = db:new_run{name = 'r' .. s, domain = 'slide', algorithm = 'temporal'}\n"
      "  for i = 0, 4 do\n"
      "    run:log(i, {eval_score = i / 8, entropy = -i, demo_level = 0.25}, {env_steps = i})\n"
      "  end\n"
      "  run:finish()\n"
      "end\n");
  ASSERT_EQ(run_taskphase(dir, {"run", script, "db=" + db}).exit_code, 0);
  auto r = run_taskphase(dir, {"plot", db, "-o", dir.file("score.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "slide: temporal (2 runs); demonstrator 0.250")) << r.out;
  r = run_taskphase(dir, {"plot", db, "--metric", "entropy", "-o", dir.file("entropy.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(contains(r.out, "demonstrator")) << r.out;
  EXPECT_TRUE(std::filesystem::file_size(dir.file("entropy.png")) > 1000);
  r = run_taskphase(dir, {"plot", db, "--demo-key", "none", "-o", dir.file("none.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_FALSE(contains(r.out, "demonstrator")) << r.out;
  r = run_taskphase(dir, {"plot", db, "--metric", "entropy", "--demo-key", "demo_level", "-o",
                          dir.file("asked.png")});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.out, "demonstrator 0.250")) << r.out;
}

TEST(ShellProgress, PlainLinesWhenNotATerminal) {
  TempDir dir;
  const auto script = dir.write("p.lua",
                                "local p = taskphase.progress{total = 20, label = 'work'}\n"
                                "for i = 1, 20 do p:update(i, 'i=' .. i) end\n"
                                "p:finish()\n");
  const auto r = run_taskphase(dir, {"run", script});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(r.out.empty()) << "progress goes to stderr";
  // One line per 10% step before the end, then the final line.
  EXPECT_EQ(std::count(r.err.begin(), r.err.end(), '\n'), 10) << r.err;
  EXPECT_TRUE(contains(r.err, "work: 2/20 (10%)")) << r.err;
  EXPECT_TRUE(contains(r.err, "work: 20/20 (100%)")) << r.err;
  EXPECT_TRUE(contains(r.err, "done in")) << r.err;
  EXPECT_FALSE(contains(r.err, "\r")) << r.err;
}

TEST(ShellProgress, BarOnRequestShowsCountsRateAndEta) {
  TempDir dir;
  const auto script = dir.write("p.lua",
                                "local p = taskphase.progress{total = 4, label = 'bar'}\n"
                                "p:update(2)\n"
                                "p:update(4)\n"
                                "p:finish('ok')\n");
  const auto r = run_taskphase(dir, {"run", script}, "", {"TP_PROGRESS=bar"});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_TRUE(contains(r.err, "\rbar [")) << r.err;
  EXPECT_TRUE(contains(r.err, "2/4")) << r.err;
  EXPECT_TRUE(contains(r.err, "ETA")) << r.err;
  EXPECT_TRUE(contains(r.err, "4/4")) << r.err;
  EXPECT_TRUE(contains(r.err, "ok\x1b[K\n")) << r.err;
}

}  // namespace
}  // namespace tp::test
