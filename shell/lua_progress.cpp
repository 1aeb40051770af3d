// Lua binding of the progress reporter: taskphase.progress{total=N, label="..."}.
#include <chrono>
#include <memory>

#include "shell/lua_modules.h"
#include "shell/lua_util.h"
#include "shell/progress.h"

namespace tp::shell {
namespace {

constexpr const char* kProgressMeta = "taskphase.Progress";

struct ProgressBox {
  std::unique_ptr<Progress> p;
};

Progress& check(lua_State* L) {
  auto* box = static_cast<ProgressBox*>(luaL_checkudata(L, 1, kProgressMeta));
  if (!box->p) luaL_error(L, "this progress reporter was already closed");
  return *box->p;
}

int progress_new(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const Config c = lua::config_from_table(L, 1);
  ProgressOptions o;
  o.total = c.integer("total", 0, 1, int64_t{1} << 53);
  o.label = c.text("label", "progress");
  const std::string mode = c.choice("mode", "auto", {"auto", "bar", "lines", "off"});
  o.mode = mode == "bar"     ? ProgressMode::bar
           : mode == "lines" ? ProgressMode::lines
           : mode == "off"   ? ProgressMode::off
                             : ProgressMode::automatic;
  o.line_every_s = c.number("every_s", 10.0, 0.01, 86400.0);
  o.line_every_pct = c.number("every_percent", 10.0, 0.1, 100.0);
  o.stream = c.choice("stream", "stderr", {"stderr", "stdout"}) == "stdout" ? stdout : stderr;
  if (!c.has("total")) throw ConfigError("taskphase.progress needs total = (a count >= 1)");
  c.reject_unknown("taskphase.progress");
  auto* box = static_cast<ProgressBox*>(lua_newuserdatauv(L, sizeof(ProgressBox), 0));
  new (box) ProgressBox{};
  luaL_setmetatable(L, kProgressMeta);
  box->p = std::make_unique<Progress>(o);
  return 1;
}

int progress_update(lua_State* L) {
  Progress& p = check(L);
  const lua_Integer done = luaL_checkinteger(L, 2);
  p.update(done, luaL_optstring(L, 3, ""));
  return 0;
}

int progress_finish(lua_State* L) {
  Progress& p = check(L);
  p.finish(luaL_optstring(L, 2, ""));
  return 0;
}

int progress_gc(lua_State* L) {
  auto* box = static_cast<ProgressBox*>(luaL_checkudata(L, 1, kProgressMeta));
  box->p.reset();  // finishes the display if the script did not
  box->~ProgressBox();
  return 0;
}

int progress_close(lua_State* L) {
  auto* box = static_cast<ProgressBox*>(luaL_checkudata(L, 1, kProgressMeta));
  if (box->p) box->p->finish();
  return 0;
}

int progress_index(lua_State* L) {
  Progress& p = check(L);
  const std::string key = luaL_checkstring(L, 2);
  if (key == "done") {
    lua_pushinteger(L, p.done());
  } else if (key == "total") {
    lua_pushinteger(L, p.total());
  } else {
    luaL_getmetafield(L, 1, "methods");
    lua_getfield(L, -1, key.c_str());
  }
  return 1;
}

int progress_tostring(lua_State* L) {
  Progress& p = check(L);
  lua_pushfstring(L, "progress %d/%d", static_cast<int>(p.done()), static_cast<int>(p.total()));
  return 1;
}

// taskphase.clock(): seconds of a monotonic wall clock (os.clock is CPU time, os.time whole
// seconds), for scripts that time their own stages.
int clock_now(lua_State* L) {
  lua_pushnumber(L, std::chrono::duration<double>(
                        std::chrono::steady_clock::now().time_since_epoch()).count());
  return 1;
}

}  // namespace

void open_progress_module(lua_State* L) {
  luaL_newmetatable(L, kProgressMeta);
  lua_newtable(L);
  TP_LUA_FIELD(L, "update", progress_update);
  TP_LUA_FIELD(L, "finish", progress_finish);
  lua_setfield(L, -2, "methods");
  TP_LUA_FIELD(L, "__index", progress_index);
  TP_LUA_FIELD(L, "__gc", progress_gc);
  TP_LUA_FIELD(L, "__close", progress_close);
  TP_LUA_FIELD(L, "__tostring", progress_tostring);
  lua_pop(L, 1);

  lua::push_taskphase_table(L);
  TP_LUA_FIELD(L, "progress", progress_new);
  TP_LUA_FIELD(L, "clock", clock_now);
  lua_pop(L, 1);
}

}  // namespace tp::shell
