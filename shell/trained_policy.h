// Where a trained agent comes from on a command line or in taskphase.evaluate: a checkpoint file,
// or DB:RUN, the latest checkpoint of a run in a results database.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

namespace tp::shell {

// The agent checkpoint `spec` names: the bytes of a checkpoint file, or of the agent part of run
// RUN's latest checkpoint in results database DB for "DB:RUN" (a run checkpoint is the blob of
// scripts/lib/checkpoint.lua). nullopt when `spec` is neither an existing file nor DB:RUN with
// an existing DB; throws when it is one of them but holds no usable checkpoint.
std::optional<std::vector<uint8_t>> trained_checkpoint(const std::string& spec);

// The agent part of a run checkpoint made by scripts/lib/checkpoint.lua (string.pack
// "<s4s4s4s4s4": magic "TPCK1", Lua state, agent, env, AIRL).
std::vector<uint8_t> agent_of_run_checkpoint(const std::string& blob);

}  // namespace tp::shell
