// Lua bindings of AIRL (taskphase.airl / taskphase.load_airl) and how learners find its hook.
#pragma once

#include <lua.hpp>

#include <memory>

#include "learners/reward_hook.h"

namespace tp::lua {

// The reward hook behind the Lua value at `idx` (an object made by taskphase.airl or
// taskphase.load_airl), or nullptr for any other value. Learners use it for
// `agent:iterate{..., reward = airl}` and call hook->process(rollout, policy, beta) after
// collecting and before computing advantages.
std::shared_ptr<RewardHook> test_reward_hook(lua_State* L, int idx);

}  // namespace tp::lua
