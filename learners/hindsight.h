// Minibatches from a replay buffer, with hindsight goal relabelling (Andrychowicz et al. 2017,
// the "future" strategy).
#pragma once

#include <functional>

#include "core/rng.h"
#include "learners/ddpg.h"
#include "learners/replay_buffer.h"

namespace tp {

// Rewards of n (achieved, desired) goal pairs, row-major goal_dim each (Domain::goal_reward).
using GoalRewardFn =
    std::function<void(int n, const float* achieved, const float* desired, float* reward)>;

// Appends `count` uniformly drawn transitions of `buffer` to rows [first, first + count) of `out`
// (whose arrays are sized for out.B rows). With relabel_k > 0 (the buffer must hold goals), each
// transition's desired goal -- the last goal_dim entries of obs and next_obs -- is replaced with
// probability 1 - 1/(1 + relabel_k) by the goal achieved after a uniformly drawn step of the same
// episode at or after it, and every drawn transition's reward is recomputed by `reward` from the
// goal achieved after it and its (possibly new) desired goal, as the reference does.
void sample_transitions(const ReplayBuffer& buffer, int first, int count, int relabel_k,
                        const GoalRewardFn& reward, Rng& rng, DdpgBatch& out);

// Sizes out's arrays for B rows of these dimensions.
void resize_batch(DdpgBatch& out, int B, int obs_dim, int act_dim);

}  // namespace tp
