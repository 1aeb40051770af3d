// Lua binding of the MPI world (taskphase.mpi) and how learners' bindings find its communicator.
#pragma once

#include <lua.hpp>

#include <memory>

#include "parallel/communicator.h"

namespace tp::lua {

// The communicator behind the Lua value at `idx` (taskphase.mpi.world), or nullptr for any other
// value.
std::shared_ptr<Communicator> test_communicator(lua_State* L, int idx);

// The optional communicator argument at `idx` of `fn` (taskphase.mpi.world, for data-parallel
// training): nullptr when absent or nil; any other value is a Lua error naming the argument.
std::shared_ptr<Communicator> optional_communicator(lua_State* L, int idx, const char* fn);

}  // namespace tp::lua
