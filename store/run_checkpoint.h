// The run checkpoint: the one blob a run's `checkpoints` row holds (loop and schedule state,
// arguments, agent, env, AIRL, and the other ranks' states), written and read here for the C++
// and the Lua side alike (scripts/lib/checkpoint.lua adds only its Lua part's text form).
#pragma once

#include <optional>
#include <stdexcept>
#include <string>
#include <string_view>
#include <vector>

namespace tp::store {

// The states of one rank beyond the first in a data-parallel run.
struct RankState {
  std::string agent, env, airl;  // airl empty without reward phasing
};

struct RunCheckpoint {
  std::string lua;               // the script's loop, schedule and arguments as a Lua table literal
  std::string agent, env, airl;  // byte strings of the C++ states (airl empty without AIRL)
  // Data-parallel runs only: ranks 1..K-1. A run of one rank has none and writes exactly the
  // five parts of rank 0 (whose agent part evaluate{policy = "DB:RUN"} reads).
  std::optional<std::vector<RankState>> ranks;
};

// A damaged or truncated blob; the message says which part.
struct RunCheckpointError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

// Layout: string.pack("<s4s4s4s4s4", "TPCK1", lua, agent, env, airl) and, with ranks,
// ("<s4I4", "TPRANKS2", K - 1) then ("<s4s4s4", agent, env, airl) per rank; each s4 is a
// little-endian uint32 length and the bytes, so no part bleeds into another and a truncated blob
// is detected. TPRANKS1 (before reward phasing ran data-parallel) has no airl part and still reads.
std::string pack_run_checkpoint(const RunCheckpoint& c);
RunCheckpoint unpack_run_checkpoint(std::string_view blob);

}  // namespace tp::store
