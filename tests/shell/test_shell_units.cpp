// In-process tests of shell pieces: value printing, completion, progress formatting, the state.
#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "shell/lua_state.h"
#include "shell/pretty_print.h"
#include "shell/progress.h"
#include "shell/repl.h"

namespace tp::shell {
namespace {

std::string show(lua_State* L, const char* expr, PrettyOptions o = {}) {
  const std::string code = std::string("return ") + expr;
  EXPECT_EQ(luaL_dostring(L, code.c_str()), LUA_OK) << lua_tostring(L, -1);
  std::string s = pretty(L, -1, o);
  lua_settop(L, 0);
  return s;
}

TEST(PrettyPrint, ScalarsAndTables) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  EXPECT_EQ(show(L, "42"), "42");
  EXPECT_EQ(show(L, "'a\\nb'"), "\"a\\nb\"");
  EXPECT_EQ(show(L, "nil"), "nil");
  EXPECT_EQ(show(L, "{}"), "{}");
  EXPECT_EQ(show(L, "{3, 2, 1, z = 1, a = 'x', [10] = true, ['not id'] = 0}"),
            "{3, 2, 1, [\"not id\"] = 0, [10] = true, a = \"x\", z = 1}");
  EXPECT_EQ(show(L, "{a = {b = {c = {d = 1}}}}"), "{a = {b = {c = {...}}}}");
}

TEST(PrettyPrint, LongTablesAreTruncatedAndBroken) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  const std::string s =
      show(L, "(function() local t = {} for i = 1, 100 do t[i] = i end return t end)()");
  EXPECT_NE(s.find("... (80 more)"), std::string::npos) << s;
  PrettyOptions narrow;
  narrow.width = 20;
  EXPECT_EQ(show(L, "{alpha = 1, beta = 2, gamma = 3}", narrow),
            "{\n  alpha = 1,\n  beta = 2,\n  gamma = 3\n}");
}

TEST(PrettyPrint, CyclesAndMetamethods) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  EXPECT_EQ(show(L, "(function() local t = {} t.self = t return t end)()"), "{self = <cycle>}");
  EXPECT_EQ(show(L, "setmetatable({}, {__tostring = function() return 'thing' end})"), "thing");
}

TEST(Completion, GlobalsNestedFieldsAndMethods) {
  LuaState state = new_lua_state();
  lua_State* L = state.get();
  auto has = [](const std::vector<std::string>& v, const std::string& s) {
    return std::find(v.begin(), v.end(), s) != v.end();
  };
  EXPECT_TRUE(has(complete(L, "taskp"), "taskphase"));
  EXPECT_TRUE(has(complete(L, "taskphase.st"), "taskphase.store"));
  EXPECT_TRUE(has(complete(L, "taskphase.store."), "taskphase.store.open"));
  EXPECT_TRUE(has(complete(L, "string.fo"), "string.format"));
  EXPECT_TRUE(has(complete(L, "whi"), "while"));
  EXPECT_TRUE(complete(L, "nosuch.thing").empty());
  ASSERT_EQ(luaL_dostring(L, "p = taskphase.progress{total = 3, mode = 'off'} s = 'abc'"), LUA_OK);
  EXPECT_TRUE(has(complete(L, "p:up"), "p:update"));
  EXPECT_TRUE(has(complete(L, "p:"), "p:finish"));
  EXPECT_EQ(lua_gettop(L), 0) << "completion leaves the stack as it found it";
}

TEST(ProgressFormat, DurationsAndRates) {
  EXPECT_EQ(Progress::format_duration(3.25), "3.2s");
  EXPECT_EQ(Progress::format_duration(185), "3m05s");
  EXPECT_EQ(Progress::format_duration(3720), "1h02m");
  EXPECT_EQ(Progress::format_rate(12.5), "12.50/s");
  EXPECT_EQ(Progress::format_rate(250000), "250.0k/s");
  EXPECT_EQ(Progress::format_rate(3.2e6), "3.20M/s");
}

TEST(ProgressReporter, RejectsBadTotalsAndClampsUpdates) {
  EXPECT_THROW(Progress({.total = 0}), std::invalid_argument);
  Progress p({.total = 10, .label = "t", .mode = ProgressMode::off});
  p.update(25);
  EXPECT_EQ(p.done(), 10);
  p.update(-3);
  EXPECT_EQ(p.done(), 0);
  p.finish();
  EXPECT_TRUE(p.finished());
}

// A resumed job's first update is where it starts: the rate counts only what this process did.
TEST(ProgressReporter, RateAndEtaCountFromTheFirstUpdate) {
  char buf[4096] = {};
  FILE* f = fmemopen(buf, sizeof buf - 1, "w");
  ASSERT_NE(f, nullptr);
  {
    Progress p({.total = 1000,
                .label = "r",
                .mode = ProgressMode::lines,
                .line_every_s = 1e9,
                .line_every_pct = 1,
                .stream = f});
    p.update(500);  // resumed at half way: nothing done yet by this process
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
    p.update(600);
  }
  std::fclose(f);
  const std::string out(buf);
  // 100 steps in at least 0.1 s: at most 1000/s (counting the 500 done before, it would be 6000/s
  // unless the machine stalled half a second), so no k/s, M/s or G/s rate.
  ASSERT_NE(out.find("r: 600/1000 (60%) "), std::string::npos) << out;
  const std::string line = out.substr(out.find("r: 600/1000"));
  EXPECT_EQ(line.find("k/s"), std::string::npos) << line;
  EXPECT_EQ(line.find("M/s"), std::string::npos) << line;
  EXPECT_EQ(line.find("G/s"), std::string::npos) << line;
  const double r = std::stod(line.substr(std::string("r: 600/1000 (60%) ").size()));
  EXPECT_LE(r, 1000.0) << line;
  EXPECT_GT(r, 0.0) << line;
}

}  // namespace
}  // namespace tp::shell
