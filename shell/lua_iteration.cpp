// The episodes part of agent:iterate's table.
#include "shell/lua_iteration.h"

#include "shell/lua_env.h"

namespace tp::lua {

void set_iteration_episodes(lua_State* L, const DomainSpec& spec, const IterationEpisodes& e) {
  lua_pushinteger(L, static_cast<lua_Integer>(e.episodes.size()));
  lua_setfield(L, -2, "episodes");
  lua_createtable(L, static_cast<int>(e.episodes.size()), 0);
  for (size_t k = 0; k < e.episodes.size(); ++k) {
    push_episode(L, spec, e.episodes[k]);
    lua_rawseti(L, -2, static_cast<lua_Integer>(k + 1));
  }
  lua_setfield(L, -2, "episode_list");
  if (!e.episodes.empty()) {
    lua_newtable(L);
    for (const auto& [k, v] : e.info) {
      lua_pushnumber(L, v);
      lua_setfield(L, -2, k.c_str());
    }
    lua_setfield(L, -2, "info");
  }
}

}  // namespace tp::lua
