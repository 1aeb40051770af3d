// An agent iteration's result as a Lua table, one layout for the on- and off-policy agents.
#pragma once

#include <lua.hpp>

#include <type_traits>

#include "core/domain.h"
#include "learners/iteration_episodes.h"

namespace tp::lua {

// Sets t[name] = value on the table at the top of the stack; integers stay Lua integers.
struct SetField {
  lua_State* L;
  template <class T>
  void operator()(const char* name, T value) const {
    if constexpr (std::is_integral_v<T>) {
      lua_pushinteger(L, static_cast<lua_Integer>(value));
    } else {
      lua_pushnumber(L, value);
    }
    lua_setfield(L, -2, name);
  }
};

// Into the table at the top of the stack: `episodes` (how many finished), `episode_list` (each
// as a table, for curriculum schedules and the results store) and, with episodes, `info` (the
// means of the domain's episode statistics).
void set_iteration_episodes(lua_State* L, const DomainSpec& spec, const IterationEpisodes& e);

// Pushes the table agent:iterate returns: every scalar statistic of `stats` (its for_each_scalar)
// and its episodes.
template <class Stats>
void push_iteration_result(lua_State* L, const DomainSpec& spec, const Stats& stats) {
  lua_newtable(L);
  for_each_scalar(stats, SetField{L});
  set_iteration_episodes(L, spec, stats);
}

}  // namespace tp::lua
