// Lua binding of the MPI world: taskphase.mpi (rank, size, the world, and small collectives).
//
// A thin translation: the scripts (scripts/lib/ranks.lua) decide what to exchange. The world is
// MPI's only when an MPI launcher started this process (mpirun, mpiexec, srun) and the build has
// MPI; otherwise it is the single process, size 1, and every collective a no-op or a copy.
#include <cstdio>
#include <cstdlib>
#include <memory>
#include <string>
#include <vector>

#include "parallel/rank_seed.h"
#include "shell/lua_modules.h"
#include "shell/lua_mpi.h"
#include "shell/lua_util.h"

namespace tp::lua {
namespace {

constexpr const char* kWorldMeta = "taskphase.Communicator";
constexpr const char* kWorldKey = "taskphase.mpi.world";  // the registry's reference to it

struct LuaWorld {
  std::shared_ptr<Communicator> comm;
};

std::shared_ptr<Communicator> open_world() {
  const int launched = launched_ranks();
  if (launched == 0) {
    // Not started by a launcher: the single process, without initialising MPI at all.
    return std::shared_ptr<Communicator>(&single_process(), [](Communicator*) {});
  }
  if (!mpi_built()) {
    if (launched == 1)
      return std::shared_ptr<Communicator>(&single_process(), [](Communicator*) {});
    // K copies of one run would each write the same results as if alone.
    std::fprintf(stderr,
                 "taskphase: started by an MPI launcher with %d processes, but this taskphase was "
                 "built without MPI (install libopenmpi-dev and reconfigure with -DTP_MPI=ON)\n",
                 launched);
    std::exit(2);
  }
  try {
    return mpi_world();
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taskphase: %s\n", e.what());
    std::exit(2);
  }
}

Communicator& world(lua_State* L) {
  lua_getfield(L, LUA_REGISTRYINDEX, kWorldKey);
  auto* w = static_cast<LuaWorld*>(luaL_testudata(L, -1, kWorldMeta));
  lua_pop(L, 1);
  if (!w) luaL_error(L, "taskphase.mpi: the world is gone");
  return *w->comm;
}

// ---- taskphase.mpi.seed(seed): this rank's seed for its own streams (rank 0: seed itself) ----
int l_seed(lua_State* L) {
  const lua_Integer seed = luaL_checkinteger(L, 1);
  if (seed < 0) luaL_error(L, "taskphase.mpi.seed: seed must be >= 0");
  lua_pushinteger(L, static_cast<lua_Integer>(rank_seed(uint64_t(seed), world(L).rank())));
  return 1;
}

// ---- taskphase.mpi.allgather(str) -> {rank 0's str, rank 1's, ...} ----
int l_allgather(lua_State* L) {
  size_t n = 0;
  const char* s = luaL_checklstring(L, 1, &n);
  const auto all =
      world(L).allgather_bytes(std::span<const uint8_t>(reinterpret_cast<const uint8_t*>(s), n));
  lua_createtable(L, static_cast<int>(all.size()), 0);
  for (size_t k = 0; k < all.size(); ++k) {
    lua_pushlstring(L, reinterpret_cast<const char*>(all[k].data()), all[k].size());
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  return 1;
}

// ---- taskphase.mpi.broadcast(str or nil) -> rank 0's str (the others may pass nil) ----
int l_broadcast(lua_State* L) {
  Communicator& w = world(L);
  std::vector<uint8_t> bytes;
  if (w.rank() == 0) {
    size_t n = 0;
    const char* s = luaL_checklstring(L, 1, &n);
    bytes.assign(reinterpret_cast<const uint8_t*>(s), reinterpret_cast<const uint8_t*>(s) + n);
  }
  broadcast_bytes(w, bytes);
  lua_pushlstring(L, reinterpret_cast<const char*>(bytes.data()), bytes.size());
  return 1;
}

// ---- taskphase.mpi.sum({x1, x2, ...}) -> element-wise sums over the ranks, in rank order ----
int l_sum(lua_State* L) {
  luaL_checktype(L, 1, LUA_TTABLE);
  const lua_Integer n = luaL_len(L, 1);
  std::vector<double> v(static_cast<size_t>(n));
  for (lua_Integer k = 1; k <= n; ++k) {
    lua_rawgeti(L, 1, k);
    int ok = 0;
    v[size_t(k - 1)] = lua_tonumberx(L, -1, &ok);
    if (!ok) luaL_error(L, "taskphase.mpi.sum: element %d is not a number", int(k));
    lua_pop(L, 1);
  }
  Communicator& w = world(L);
  // Every rank must pass as many numbers; a mismatch would corrupt the exchange, so check first.
  double len[1] = {double(n)};
  std::vector<double> lens(size_t(w.size()));
  w.allgather(len, lens);
  for (double x : lens)
    if (x != double(n))
      luaL_error(L, "taskphase.mpi.sum: the ranks passed lists of different lengths");
  w.allreduce_sum(std::span<double>(v));
  lua_createtable(L, static_cast<int>(n), 0);
  for (lua_Integer k = 1; k <= n; ++k) {
    lua_pushnumber(L, v[size_t(k - 1)]);
    lua_rawseti(L, -2, k);
  }
  return 1;
}

int l_barrier(lua_State* L) {
  world(L).barrier();
  return 0;
}

int w_gc(lua_State* L) {
  static_cast<LuaWorld*>(luaL_checkudata(L, 1, kWorldMeta))->~LuaWorld();
  return 0;
}

int w_tostring(lua_State* L) {
  auto* w = static_cast<LuaWorld*>(luaL_checkudata(L, 1, kWorldMeta));
  lua_pushfstring(L, "taskphase.Communicator(rank %d of %d)", w->comm->rank(), w->comm->size());
  return 1;
}

}  // namespace

// Size of the world this process opened, for abort_other_ranks (which runs after the state that
// held the world may be gone).
int g_world_size = 1;

std::shared_ptr<Communicator> test_communicator(lua_State* L, int idx) {
  auto* w = static_cast<LuaWorld*>(luaL_testudata(L, idx, kWorldMeta));
  return w ? w->comm : nullptr;
}

std::shared_ptr<Communicator> optional_communicator(lua_State* L, int idx, const char* fn) {
  if (lua_isnoneornil(L, idx)) return nullptr;
  auto comm = test_communicator(L, idx);
  if (!comm) luaL_error(L, "%s: argument %d must be taskphase.mpi.world", fn, idx);
  return comm;
}

}  // namespace tp::lua

namespace tp::shell {

void open_mpi_module(lua_State* L) {
  using namespace tp::lua;
  if (luaL_newmetatable(L, kWorldMeta)) {
    TP_LUA_FIELD(L, "__gc", w_gc);
    TP_LUA_FIELD(L, "__tostring", w_tostring);
  }
  lua_pop(L, 1);
  std::shared_ptr<Communicator> comm = open_world();
  g_world_size = comm->size();

  push_taskphase_table(L);
  lua_newtable(L);
  lua_pushboolean(L, mpi_built());
  lua_setfield(L, -2, "built");
  lua_pushinteger(L, comm->rank());
  lua_setfield(L, -2, "rank");
  lua_pushinteger(L, comm->size());
  lua_setfield(L, -2, "size");
  void* mem = lua_newuserdatauv(L, sizeof(LuaWorld), 0);
  new (mem) LuaWorld{std::move(comm)};
  luaL_setmetatable(L, kWorldMeta);
  lua_pushvalue(L, -1);
  lua_setfield(L, LUA_REGISTRYINDEX, kWorldKey);
  lua_setfield(L, -2, "world");
  TP_LUA_FIELD(L, "seed", l_seed);
  TP_LUA_FIELD(L, "allgather", l_allgather);
  TP_LUA_FIELD(L, "broadcast", l_broadcast);
  TP_LUA_FIELD(L, "sum", l_sum);
  TP_LUA_FIELD(L, "barrier", l_barrier);
  lua_setfield(L, -2, "mpi");
  lua_pop(L, 1);
}

void abort_other_ranks(int code) {
  if (tp::lua::g_world_size > 1) mpi_abort(code);
}

}  // namespace tp::shell
