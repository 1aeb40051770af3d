// Lua state creation (with the list of modules) and protected calls with tracebacks and Ctrl-C.
#include "shell/lua_state.h"

#include <csignal>
#include <cstdio>

#include "shell/lua_modules.h"
#include "shell/lua_util.h"
#include "store/results_store.h"

namespace tp::shell {
namespace {

// Opens every module of the `taskphase` table on a fresh state.
void open_modules(lua_State* L) {
  // ==========================================================================================
  // THE MODULE LIST. To add a module: declare its opener in shell/lua_modules.h, add its file to
  // shell/CMakeLists.txt and add one line here. Order does not matter.
  // ==========================================================================================
  open_store_module(L);
  open_progress_module(L);
  open_env_module(L);
  open_learners_module(L);
  open_airl_module(L);
  open_off_policy_module(L);
  open_mpi_module(L);
  open_bench_module(L);
}

// Ctrl-C handling, following the approach of the reference `lua` interpreter: the signal handler
// only installs a hook; the hook raises the error from inside the VM, at a safe point.
lua_State* volatile g_running = nullptr;
volatile std::sig_atomic_t g_interrupted = 0;

void interrupt_hook(lua_State* L, lua_Debug*) {
  lua_sethook(L, nullptr, 0, 0);
  luaL_error(L, "interrupted");
}

void on_signal(int sig) {
  // A second signal while the first is pending kills the process the default way.
  std::signal(sig, SIG_DFL);
  g_interrupted = 1;
  if (lua_State* L = g_running) {
    lua_sethook(L, interrupt_hook, LUA_MASKCALL | LUA_MASKRET | LUA_MASKCOUNT, 1);
  }
}

}  // namespace

void LuaStateDeleter::operator()(lua_State* L) const {
  if (!L) return;
  close_open_runs(L, StateEnd::clean, "");
  lua_close(L);
}

LuaState new_lua_state() {
  LuaState state(luaL_newstate());
  if (!state) throw std::runtime_error("cannot create a Lua state (out of memory)");
  lua_State* L = state.get();
  luaL_openlibs(L);
  tp::lua::push_taskphase_table(L);
  lua_pushstring(L, tp::store::code_version());
  lua_setfield(L, -2, "version");
  lua_pop(L, 1);
  open_modules(L);
  return state;
}

int traceback_handler(lua_State* L) {
  const char* msg = lua_tostring(L, 1);
  if (!msg) {
    if (luaL_callmeta(L, 1, "__tostring") && lua_type(L, -1) == LUA_TSTRING) {
      msg = lua_tostring(L, -1);
    } else {
      msg = lua_pushfstring(L, "(error object is a %s value)", luaL_typename(L, 1));
    }
  }
  luaL_traceback(L, L, msg, 1);
  return 1;
}

int protected_call(lua_State* L, int nargs, int nresults) {
  const int base = lua_gettop(L) - nargs;
  lua_pushcfunction(L, traceback_handler);
  lua_insert(L, base);
  g_interrupted = 0;
  g_running = L;
  auto old_int = std::signal(SIGINT, on_signal);
  auto old_term = std::signal(SIGTERM, on_signal);
  const int status = lua_pcall(L, nargs, nresults, base);
  std::signal(SIGINT, old_int == SIG_ERR ? SIG_DFL : old_int);
  std::signal(SIGTERM, old_term == SIG_ERR ? SIG_DFL : old_term);
  g_running = nullptr;
  lua_sethook(L, nullptr, 0, 0);
  lua_remove(L, base);
  return status;
}

bool last_call_interrupted() {
  return g_interrupted != 0;
}

void report_error(lua_State* L) {
  const char* msg = lua_tostring(L, -1);
  std::fflush(stdout);
  std::fprintf(stderr, "%s\n", msg ? msg : "(error object is not a string)");
  std::fflush(stderr);
  lua_pop(L, 1);
}

}  // namespace tp::shell
