// In-process tests of shell pieces: value printing, completion, progress formatting, the state.
#include <gtest/gtest.h>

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

}  // namespace
}  // namespace tp::shell
