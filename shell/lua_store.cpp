// Lua binding of the results store: taskphase.store.open(path) -> db, db:new_run{...} -> run.
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "core/json.h"
#include "shell/lua_modules.h"
#include "shell/lua_util.h"
#include "store/results_store.h"
#include "store/run_checkpoint.h"

namespace tp::shell {
namespace {

using store::ResultsStore;

constexpr const char* kDbMeta = "taskphase.store.Database";
constexpr const char* kRunMeta = "taskphase.store.Run";
// Registry table {run userdata = true} of the runs this state opened and has not closed yet.
constexpr const char* kOpenRuns = "taskphase.store.open_runs";

struct DbBox {
  std::shared_ptr<ResultsStore> store;
};

struct RunBox {
  std::shared_ptr<ResultsStore> store;
  int64_t id = 0;
  bool open = false;  // owned by this process and still 'running'
  std::chrono::steady_clock::time_point since;
  double wall_offset = 0;  // wall_s already logged before this process took the run over
};

ResultsStore& check_db(lua_State* L, int idx = 1) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, idx, kDbMeta));
  if (!box->store) luaL_error(L, "this database was closed");
  return *box->store;
}

RunBox& check_run(lua_State* L, int idx = 1) {
  return *static_cast<RunBox*>(luaL_checkudata(L, idx, kRunMeta));
}

RunBox& check_open_run(lua_State* L) {
  RunBox& r = check_run(L);
  if (!r.open)
    luaL_error(L, "run %d is closed (status %s)", static_cast<int>(r.id),
               r.store->status(r.id).c_str());
  return r;
}

void json_string(std::string& out, const char* s, size_t n) {
  append_json_string(out, std::string_view(s, n));
}

// JSON of a scalar Lua value (number, string, boolean) at `idx`; raises a Lua error for others.
void json_scalar(lua_State* L, std::string& out, int idx, const char* key) {
  switch (lua_type(L, idx)) {
    case LUA_TBOOLEAN:
      out += lua_toboolean(L, idx) ? "true" : "false";
      return;
    case LUA_TNUMBER: {
      if (lua_isinteger(L, idx)) {
        out += std::to_string(lua_tointeger(L, idx));
      } else {
        append_json_number(out, lua_tonumber(L, idx));
      }
      return;
    }
    case LUA_TSTRING: {
      size_t n = 0;
      const char* s = lua_tolstring(L, idx, &n);
      json_string(out, s, n);
      return;
    }
    default:
      luaL_error(L, "episode field '%s' must be a number, string or boolean (got %s)", key,
                 luaL_typename(L, idx));
  }
}

// Reads metrics {key = number | boolean | {nested...}} into (key, value) pairs.
void read_metrics(lua_State* L, int idx, const std::string& prefix,
                  std::vector<std::pair<std::string, double>>& out) {
  idx = lua_absindex(L, idx);
  lua_pushnil(L);
  while (lua_next(L, idx) != 0) {
    if (lua_type(L, -2) != LUA_TSTRING) {
      luaL_error(L, "metric names must be strings (got a %s key)", luaL_typename(L, -2));
    }
    const std::string key = prefix + lua_tostring(L, -2);
    switch (lua_type(L, -1)) {
      case LUA_TNUMBER:
        out.emplace_back(key, lua_tonumber(L, -1));
        break;
      case LUA_TBOOLEAN:
        out.emplace_back(key, lua_toboolean(L, -1) ? 1.0 : 0.0);
        break;
      case LUA_TTABLE:
        read_metrics(L, -1, key + ".", out);
        break;
      default:
        luaL_error(L, "metric '%s' must be a number (got %s)", key.c_str(), luaL_typename(L, -1));
    }
    lua_pop(L, 1);
  }
}

// Reads a list of episode tables. Known fields: ret (or return), length, instance, score,
// success; every other field goes into the JSON `info`.
std::vector<store::Episode> read_episodes(lua_State* L, int idx) {
  idx = lua_absindex(L, idx);
  luaL_checktype(L, idx, LUA_TTABLE);
  std::vector<store::Episode> out;
  const lua_Integer n = static_cast<lua_Integer>(lua_rawlen(L, idx));
  for (lua_Integer i = 1; i <= n; ++i) {
    if (lua_rawgeti(L, idx, i) != LUA_TTABLE) {
      luaL_error(L, "episode %d must be a table {ret=, length=, ...}", static_cast<int>(i));
    }
    const int e = lua_gettop(L);
    store::Episode ep;
    bool has_ret = false, has_len = false;
    // Sorted by name: Lua's table order changes from one process to the next, and the same
    // seed must store the same text.
    std::map<std::string, std::string> info;
    lua_pushnil(L);
    while (lua_next(L, e) != 0) {
      if (lua_type(L, -2) != LUA_TSTRING) {
        luaL_error(L, "episode %d: field names must be strings", static_cast<int>(i));
      }
      const std::string k = lua_tostring(L, -2);
      auto number = [&]() {
        if (lua_type(L, -1) != LUA_TNUMBER) {
          luaL_error(L, "episode %d: '%s' must be a number (got %s)", static_cast<int>(i),
                     k.c_str(), luaL_typename(L, -1));
        }
        return lua_tonumber(L, -1);
      };
      if (k == "ret" || k == "return") {
        ep.ret = number();
        has_ret = true;
      } else if (k == "length") {
        ep.length = static_cast<int64_t>(number());
        has_len = true;
      } else if (k == "instance") {
        ep.instance = static_cast<int64_t>(number());
      } else if (k == "score") {
        ep.score = number();
      } else if (k == "success") {
        ep.success = lua_type(L, -1) == LUA_TBOOLEAN ? static_cast<bool>(lua_toboolean(L, -1))
                                                     : number() != 0;
      } else {
        json_scalar(L, info[k], -1, k.c_str());
      }
      lua_pop(L, 1);
    }
    if (!has_ret || !has_len) {
      luaL_error(L, "episode %d needs ret and length", static_cast<int>(i));
    }
    ep.info_json = "{";
    for (const auto& [k, v] : info) {
      if (ep.info_json.size() > 1) ep.info_json += ',';
      json_string(ep.info_json, k.data(), k.size());
      ep.info_json += ':' + v;
    }
    ep.info_json += '}';
    out.push_back(std::move(ep));
    lua_pop(L, 1);
  }
  return out;
}

void push_sql_value(lua_State* L, const store::SqlValue& v) {
  switch (v.index()) {
    case 0:
      lua_pushnil(L);
      break;
    case 1:
      lua_pushinteger(L, std::get<int64_t>(v));
      break;
    case 2:
      lua_pushnumber(L, std::get<double>(v));
      break;
    case 3: {
      const auto& s = std::get<std::string>(v);
      lua_pushlstring(L, s.data(), s.size());
      break;
    }
    default: {
      const auto& b = std::get<store::Blob>(v).bytes;
      lua_pushlstring(L, b.data(), b.size());
    }
  }
}

store::SqlValue to_sql_value(lua_State* L, int idx) {
  switch (lua_type(L, idx)) {
    case LUA_TNIL:
      return {};
    case LUA_TBOOLEAN:
      return int64_t{lua_toboolean(L, idx) ? 1 : 0};
    case LUA_TNUMBER:
      if (lua_isinteger(L, idx)) return int64_t{lua_tointeger(L, idx)};
      return lua_tonumber(L, idx);
    case LUA_TSTRING:
      return std::string(lua_tostring(L, idx));
    default:
      luaL_error(L, "SQL parameter %d must be nil, a boolean, number or string (got %s)", idx - 2,
                 luaL_typename(L, idx));
      return {};
  }
}

void push_run(lua_State* L, std::shared_ptr<ResultsStore> s, int64_t id, double wall_offset) {
  auto* box = static_cast<RunBox*>(lua_newuserdatauv(L, sizeof(RunBox), 0));
  new (box) RunBox{std::move(s), id, true, std::chrono::steady_clock::now(), wall_offset};
  luaL_setmetatable(L, kRunMeta);
  // Remember it so that the end of the state closes it with the right status.
  luaL_getsubtable(L, LUA_REGISTRYINDEX, kOpenRuns);
  lua_pushvalue(L, -2);
  lua_pushboolean(L, 1);
  lua_rawset(L, -3);
  lua_pop(L, 1);
}

void forget_run(lua_State* L, int idx) {
  idx = lua_absindex(L, idx);
  luaL_getsubtable(L, LUA_REGISTRYINDEX, kOpenRuns);
  lua_pushvalue(L, idx);
  lua_pushnil(L);
  lua_rawset(L, -3);
  lua_pop(L, 1);
}

// ---- taskphase.store ----------------------------------------------------------------------

int store_open(lua_State* L) {
  const std::string path = luaL_checkstring(L, 1);
  if (!lua_isnoneornil(L, 2)) {
    // No options are defined yet; any key given is a typo and is reported as such.
    const Config c = lua::config_from_table(L, 2);
    c.reject_unknown("taskphase.store.open");
  }
  auto* box = static_cast<DbBox*>(lua_newuserdatauv(L, sizeof(DbBox), 0));
  new (box) DbBox{};
  luaL_setmetatable(L, kDbMeta);
  box->store = std::make_shared<ResultsStore>(path);
  return 1;
}

// ---- db methods ---------------------------------------------------------------------------

int db_new_run(lua_State* L) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, 1, kDbMeta));
  check_db(L);
  luaL_checktype(L, 2, LUA_TTABLE);
  const Config c = lua::config_from_table(L, 2);
  store::RunInfo info;
  info.name = c.text("name", "");
  info.domain = c.text("domain", "");
  info.algorithm = c.text("algorithm", "");
  info.seed = c.integer("seed", 0, -(int64_t{1} << 53), int64_t{1} << 53);
  info.experiment = c.text("experiment", "");
  info.config_json = c.section("config").to_json();
  c.reject_unknown("db:new_run");
  if (info.name.empty()) throw ConfigError("db:new_run needs name = \"...\" (a non-empty string)");
  const int64_t id = box->store->new_run(info);
  push_run(L, box->store, id, 0);
  return 1;
}

int db_resume(lua_State* L) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, 1, kDbMeta));
  check_db(L);
  const lua_Integer id = luaL_checkinteger(L, 2);
  box->store->resume(id);
  auto q = box->store->db().prepare("SELECT coalesce(max(wall_s), 0) FROM metrics WHERE run = ?1");
  q.bind(1, int64_t{id});
  q.step();
  const double offset = q.real(0);
  q.reset();
  push_run(L, box->store, id, offset);
  return 1;
}

// latest_checkpoint's Lua results: iteration and blob, or nil when the run has none.
int push_checkpoint(lua_State* L, const std::optional<store::Checkpoint>& c) {
  if (!c) {
    lua_pushnil(L);
    return 1;
  }
  lua_pushinteger(L, c->iter);
  lua_pushlstring(L, c->blob.data(), c->blob.size());
  return 2;
}

// A run's latest checkpoint read without taking the run over (db:resume marks it running), so a
// script can check a resume's arguments before anything in the store changes;
// db:latest_checkpoint(id, iter) the latest at or before iteration iter.
int db_latest_checkpoint(lua_State* L) {
  ResultsStore& s = check_db(L);
  const lua_Integer id = luaL_checkinteger(L, 2);
  std::optional<int64_t> at;
  if (!lua_isnoneornil(L, 3)) at = luaL_checkinteger(L, 3);
  return push_checkpoint(L, s.latest_checkpoint(id, at));
}

int db_query(lua_State* L) {
  ResultsStore& s = check_db(L);
  const char* sql = luaL_checkstring(L, 2);
  store::Statement st = s.db().prepare(sql);
  // Reading only: a query that writes could break the store's own bookkeeping (phases'
  // last_iter, a run's status) behind its back. Writes go through the run's calls.
  if (!st.readonly()) {
    return luaL_error(L,
                      "db:query is read-only; change a run through its calls (run:log, "
                      "run:phase, run:rewind, run:checkpoint, run:finish, ...) or db:exec");
  }
  const int nparams = lua_gettop(L) - 2;
  if (nparams != st.parameter_count()) {
    luaL_error(L, "the query takes %d parameter(s) but %d were given", st.parameter_count(),
               nparams);
  }
  for (int i = 1; i <= nparams; ++i) st.bind(i, to_sql_value(L, 2 + i));
  const store::ResultSet rs = store::fetch_all(st);
  lua_createtable(L, static_cast<int>(rs.rows.size()), 0);
  for (size_t r = 0; r < rs.rows.size(); ++r) {
    lua_createtable(L, 0, static_cast<int>(rs.columns.size()));
    for (size_t c = 0; c < rs.columns.size(); ++c) {
      push_sql_value(L, rs.rows[r][c]);
      lua_setfield(L, -2, rs.columns[c].c_str());
    }
    lua_rawseti(L, -2, static_cast<lua_Integer>(r + 1));
  }
  return 1;
}

int db_exec(lua_State* L) {
  check_db(L).db().exec(luaL_checkstring(L, 2));
  return 0;
}

int db_close(lua_State* L) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, 1, kDbMeta));
  box->store.reset();  // runs keep their own reference and stay writable
  return 0;
}

int db_gc(lua_State* L) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, 1, kDbMeta));
  box->~DbBox();
  return 0;
}

int db_index(lua_State* L) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, 1, kDbMeta));
  const std::string key = luaL_checkstring(L, 2);
  if (key == "path" && box->store) {
    lua_pushstring(L, box->store->db().path().c_str());
  } else if (key == "recovered" && box->store) {
    lua_pushinteger(L, box->store->recovered_runs());
  } else {
    luaL_getmetafield(L, 1, "methods");
    lua_getfield(L, -1, key.c_str());
  }
  return 1;
}

int db_tostring(lua_State* L) {
  auto* box = static_cast<DbBox*>(luaL_checkudata(L, 1, kDbMeta));
  if (box->store) {
    lua_pushfstring(L, "results database %s", box->store->db().path().c_str());
  } else {
    lua_pushstring(L, "results database (closed)");
  }
  return 1;
}

// ---- run methods --------------------------------------------------------------------------

int run_log(lua_State* L) {
  RunBox& r = check_open_run(L);
  const int64_t iter = lua_isnoneornil(L, 2) ? r.store->next_iter(r.id) : luaL_checkinteger(L, 2);
  if (iter < 0) luaL_error(L, "iteration must be >= 0 (got %d)", static_cast<int>(iter));
  std::vector<std::pair<std::string, double>> metrics;
  if (!lua_isnoneornil(L, 3)) {
    luaL_checktype(L, 3, LUA_TTABLE);
    read_metrics(L, 3, "", metrics);
  }
  store::IterationStats stats;
  std::vector<store::Episode> episodes;
  bool wall_given = false;
  if (!lua_isnoneornil(L, 4)) {
    luaL_checktype(L, 4, LUA_TTABLE);
    lua_pushnil(L);
    while (lua_next(L, 4) != 0) {
      const std::string k = lua_type(L, -2) == LUA_TSTRING ? lua_tostring(L, -2) : "?";
      if (k == "env_steps") {
        stats.env_steps = luaL_checkinteger(L, -1);
      } else if (k == "wall_s") {
        stats.wall_s = luaL_checknumber(L, -1);
        wall_given = true;
      } else if (k == "episodes") {
        episodes = read_episodes(L, -1);
      } else {
        luaL_error(L,
                   "unknown config key '%s' for run:log; known keys: env_steps, episodes, wall_s",
                   k.c_str());
      }
      lua_pop(L, 1);
    }
  }
  if (!wall_given) {
    stats.wall_s =
        r.wall_offset +
        std::chrono::duration<double>(std::chrono::steady_clock::now() - r.since).count();
  }
  r.store->log(r.id, iter, metrics, stats, episodes);
  return 0;
}

int run_episodes(lua_State* L) {
  RunBox& r = check_open_run(L);
  const int64_t iter = luaL_checkinteger(L, 2);
  r.store->episodes(r.id, iter, read_episodes(L, 3));
  return 0;
}

int run_phase(lua_State* L) {
  RunBox& r = check_open_run(L);
  const double beta = luaL_checknumber(L, 2);
  const int64_t iter = lua_isnoneornil(L, 3) ? r.store->next_iter(r.id) : luaL_checkinteger(L, 3);
  lua_pushinteger(L, r.store->phase(r.id, beta, iter));
  return 1;
}

int run_checkpoint(lua_State* L) {
  RunBox& r = check_open_run(L);
  const int64_t iter = luaL_checkinteger(L, 2);
  size_t n = 0;
  const char* blob = luaL_checklstring(L, 3, &n);
  bool replace_older = false;
  if (!lua_isnoneornil(L, 4)) {
    Config c = tp::lua::config_from_table(L, 4);
    replace_older = c.flag("replace_older", false);
    c.reject_unknown("run:checkpoint");
  }
  r.store->checkpoint(r.id, iter, std::string(blob, n), replace_older);
  return 0;
}

int run_rewind(lua_State* L) {
  RunBox& r = check_open_run(L);
  const int64_t iter = luaL_checkinteger(L, 2);
  if (iter < -1)
    luaL_error(L, "run:rewind: iteration must be >= -1 (got %d)", static_cast<int>(iter));
  r.store->rewind(r.id, iter);
  return 0;
}

int run_latest_checkpoint(lua_State* L) {
  RunBox& r = check_run(L);
  return push_checkpoint(L, r.store->latest_checkpoint(r.id));
}

void end(lua_State* L, RunBox& r, const char* status, const std::string& error) {
  r.store->end_run(r.id, status, error);
  r.open = false;
  forget_run(L, 1);
}

int run_finish(lua_State* L) {
  end(L, check_open_run(L), "finished", "");
  return 0;
}

int run_fail(lua_State* L) {
  RunBox& r = check_open_run(L);
  end(L, r, "failed", luaL_optstring(L, 2, "failed"));
  return 0;
}

// `local run <close> = db:new_run{...}`: finished on normal exit of the block, failed on error.
int run_close(lua_State* L) {
  RunBox& r = check_run(L);
  if (!r.open) return 0;
  if (lua_isnoneornil(L, 2)) {
    end(L, r, "finished", "");
  } else {
    // The error object has already been through the message handler: keep only the message.
    std::string msg = luaL_tolstring(L, 2, nullptr);
    msg = msg.substr(0, msg.find("\nstack traceback:"));
    end(L, r, "failed", msg);
  }
  return 0;
}

int run_gc(lua_State* L) {
  check_run(L).~RunBox();
  return 0;
}

int run_index(lua_State* L) {
  RunBox& r = check_run(L);
  const std::string key = luaL_checkstring(L, 2);
  if (key == "id") {
    lua_pushinteger(L, r.id);
  } else if (key == "status") {
    lua_pushstring(L, r.store->status(r.id).c_str());
  } else {
    luaL_getmetafield(L, 1, "methods");
    lua_getfield(L, -1, key.c_str());
  }
  return 1;
}

int run_tostring(lua_State* L) {
  RunBox& r = check_run(L);
  lua_pushfstring(L, "run %d (%s)", static_cast<int>(r.id), r.store->status(r.id).c_str());
  return 1;
}

void new_class(lua_State* L, const char* name, const luaL_Reg* methods, lua_CFunction index,
               lua_CFunction gc, lua_CFunction tostring) {
  luaL_newmetatable(L, name);
  lua_newtable(L);
  for (const luaL_Reg* m = methods; m->name; ++m) {
    lua_pushcfunction(L, m->func);
    lua_setfield(L, -2, m->name);
  }
  lua_setfield(L, -2, "methods");
  lua_pushcfunction(L, index);
  lua_setfield(L, -2, "__index");
  lua_pushcfunction(L, gc);
  lua_setfield(L, -2, "__gc");
  lua_pushcfunction(L, tostring);
  lua_setfield(L, -2, "__tostring");
}

// A string field of the table at idx ("" when absent).
std::string string_field(lua_State* L, int idx, const char* key) {
  lua_getfield(L, idx, key);
  size_t n = 0;
  const char* s = lua_isnil(L, -1) ? "" : luaL_checklstring(L, -1, &n);
  std::string out(s, n);
  lua_pop(L, 1);
  return out;
}

void set_string(lua_State* L, const char* key, const std::string& s) {
  lua_pushlstring(L, s.data(), s.size());
  lua_setfield(L, -2, key);
}

// taskphase.store.pack_run_checkpoint{lua =, agent =, env =, airl =, ranks = {{agent =, env =,
// airl =}, ...}} -> the blob (store/run_checkpoint.h).
int pack_run_checkpoint(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  store::RunCheckpoint c;
  c.lua = string_field(L, 1, "lua");
  c.agent = string_field(L, 1, "agent");
  c.env = string_field(L, 1, "env");
  c.airl = string_field(L, 1, "airl");
  lua_getfield(L, 1, "ranks");
  if (!lua_isnil(L, -1)) {
    luaL_checktype(L, -1, LUA_TTABLE);
    c.ranks.emplace();
    const lua_Integer n = luaL_len(L, -1);
    for (lua_Integer r = 1; r <= n; ++r) {
      lua_rawgeti(L, -1, r);
      luaL_checktype(L, -1, LUA_TTABLE);
      const int t = lua_gettop(L);
      c.ranks->push_back(
          {string_field(L, t, "agent"), string_field(L, t, "env"), string_field(L, t, "airl")});
      lua_pop(L, 1);
    }
  }
  lua_pop(L, 1);
  const std::string blob = store::pack_run_checkpoint(c);
  lua_pushlstring(L, blob.data(), blob.size());
  return 1;
}

// taskphase.store.unpack_run_checkpoint(blob) -> the table pack_run_checkpoint takes, or nil and
// the reason (a damaged blob is the caller's error to word).
int unpack_run_checkpoint(lua_State* L) {
  size_t n = 0;
  const char* s = luaL_checklstring(L, 1, &n);
  store::RunCheckpoint c;
  try {
    c = store::unpack_run_checkpoint(std::string_view(s, n));
  } catch (const store::RunCheckpointError& e) {
    lua_pushnil(L);
    lua_pushstring(L, e.what());
    return 2;
  }
  lua_newtable(L);
  set_string(L, "lua", c.lua);
  set_string(L, "agent", c.agent);
  set_string(L, "env", c.env);
  set_string(L, "airl", c.airl);
  if (c.ranks) {
    lua_createtable(L, static_cast<int>(c.ranks->size()), 0);
    for (size_t r = 0; r < c.ranks->size(); ++r) {
      lua_createtable(L, 0, 3);
      set_string(L, "agent", (*c.ranks)[r].agent);
      set_string(L, "env", (*c.ranks)[r].env);
      set_string(L, "airl", (*c.ranks)[r].airl);
      lua_rawseti(L, -2, static_cast<lua_Integer>(r + 1));
    }
    lua_setfield(L, -2, "ranks");
  }
  return 1;
}

}  // namespace

void open_store_module(lua_State* L) {
  using lua::guard;
  const luaL_Reg db_methods[] = {{"new_run", guard<db_new_run>},
                                 {"resume", guard<db_resume>},
                                 {"latest_checkpoint", guard<db_latest_checkpoint>},
                                 {"query", guard<db_query>},
                                 {"exec", guard<db_exec>},
                                 {"close", guard<db_close>},
                                 {nullptr, nullptr}};
  new_class(L, kDbMeta, db_methods, guard<db_index>, db_gc, guard<db_tostring>);
  lua_pushcfunction(L, guard<db_close>);
  lua_setfield(L, -2, "__close");
  lua_pop(L, 1);

  const luaL_Reg run_methods[] = {{"log", guard<run_log>},
                                  {"episodes", guard<run_episodes>},
                                  {"phase", guard<run_phase>},
                                  {"checkpoint", guard<run_checkpoint>},
                                  {"latest_checkpoint", guard<run_latest_checkpoint>},
                                  {"rewind", guard<run_rewind>},
                                  {"finish", guard<run_finish>},
                                  {"fail", guard<run_fail>},
                                  {nullptr, nullptr}};
  new_class(L, kRunMeta, run_methods, guard<run_index>, run_gc, guard<run_tostring>);
  lua_pushcfunction(L, guard<run_close>);
  lua_setfield(L, -2, "__close");
  lua_pop(L, 1);

  lua::push_taskphase_table(L);
  lua_newtable(L);
  TP_LUA_FIELD(L, "open", store_open);
  TP_LUA_FIELD(L, "pack_run_checkpoint", pack_run_checkpoint);
  TP_LUA_FIELD(L, "unpack_run_checkpoint", unpack_run_checkpoint);
  lua_setfield(L, -2, "store");
  lua_pop(L, 1);
}

void close_open_runs(lua_State* L, StateEnd how, const std::string& error) {
  const char* status = how == StateEnd::clean    ? "finished"
                       : how == StateEnd::failed ? "failed"
                                                 : "interrupted";
  if (lua_getfield(L, LUA_REGISTRYINDEX, kOpenRuns) != LUA_TTABLE) {
    lua_pop(L, 1);
    return;
  }
  const int t = lua_gettop(L);
  lua_pushnil(L);
  while (lua_next(L, t) != 0) {
    auto* r = static_cast<RunBox*>(luaL_testudata(L, -2, kRunMeta));
    if (r && r->open) {
      try {
        r->store->end_run(r->id, status, error);
      } catch (const std::exception& e) {
        std::fprintf(stderr, "taskphase: could not close run %d: %s\n", static_cast<int>(r->id),
                     e.what());
      }
      r->open = false;
    }
    lua_pop(L, 1);
  }
  lua_pop(L, 1);
  lua_newtable(L);
  lua_setfield(L, LUA_REGISTRYINDEX, kOpenRuns);
}

}  // namespace tp::shell
