// Rollout: one batch of experience in contiguous [T x N x dim] arrays, and its collector.
#pragma once

#include <cstdint>
#include <vector>

#include "batch/control_mixer.h"
#include "batch/policy.h"
#include "batch/vec_env.h"
#include "core/rng.h"

namespace tp {

// Index (t, i) of a [T x N] array is t * N + i; per-step rows of width d start at (t * N + i) * d.
struct Rollout {
  int T = 0, N = 0, obs_dim = 0, act_dim = 0;
  std::vector<float> obs;      // [T x N x obs_dim] s_t (raw, un-normalised)
  std::vector<float> actions;  // [T x N x act_dim] executed action: the unclipped Gaussian
                               // sample on agent steps, the demonstrator's on demo steps
  std::vector<float> logp;     // [T x N] behaviour log-prob: log pi_old (agent) or log mu (demo)
  std::vector<float> values;   // [T x N] V(s_t) from the critic at collection time
  std::vector<float> env_rewards;   // [T x N] target reward R_f as returned by the domain
  std::vector<float> rewards;       // [T x N] reward to learn from; equals env_rewards unless a
                                    // reward mixer rewrote it (reward phasing)
  std::vector<uint8_t> terminated;  // [T x N] true terminal state after step t
  std::vector<uint8_t> truncated;   // [T x N] time limit reached after step t
  std::vector<uint8_t> demo;        // [T x N] 0 agent, 1 demonstrator's script, 2 demonstrator's
                                    // randomly injected action (tank's stochastic demonstrator)
  // [T x N x act_dim] the deterministic demonstrator's action at s_t on every step, when the
  // collector was asked to label (an interactive expert's labels, as DAgger uses); else empty.
  std::vector<float> expert_actions;
  std::vector<float> final_values;  // [T x N] V(final observation) where truncated, else 0
  std::vector<int32_t> final_row;   // [T x N] row into final_obs where the episode ended, else -1
  std::vector<float> final_obs;    // [F x obs_dim] last observations of episodes ended in the batch
  std::vector<float> last_obs;     // [N x obs_dim] s_T, the observation after the last step
  std::vector<float> last_values;  // [N] V(s_T) to bootstrap the rollout end
  std::vector<EpisodeRecord> episodes;  // episodes finished during collection
  int64_t env_steps = 0;
  // Where collection's time went: stepping the env, the policy's forward passes (actions and
  // bootstrap values) and the demonstrator with the mixer (wall seconds).
  double env_seconds = 0, policy_seconds = 0, demo_seconds = 0;

  void resize(int T, int N, int obs_dim, int act_dim);
  // s_{t+1} for (t, i): the final observation where the episode ended at t, else obs at t + 1
  // (or last_obs at t = T - 1).
  const float* next_obs(int t, int i) const;
  double demo_share() const;
};

// Collects rollouts from a VecEnv with a policy, mixing control with the demonstrator.
// Owns the per-instance random streams for policy noise, so instance i's experience depends only
// on (seed, i); its state is part of a learner's checkpoint.
class RolloutCollector {
 public:
  RolloutCollector(int n, int act_dim, uint64_t seed);

  // Runs T steps. `mixer` may be null (the agent acts everywhere). With deterministic = true the
  // policy's mean action is used on agent steps. With label_expert = true the demonstrator is
  // asked for its action on every step, whoever acts, into out.expert_actions.
  void collect(VecEnv& env, BatchPolicy& policy, ControlMixer* mixer, int T, Rollout& out,
               bool deterministic = false, bool label_expert = false);

  std::vector<uint8_t> save_state() const;
  void load_state(const std::vector<uint8_t>& bytes);

 private:
  int n_, act_dim_;
  std::vector<Rng> noise_rng_;
  std::vector<float> noise_, agent_act_, agent_logp_, clipped_, demo_act_, demo_logp_;
  std::vector<uint8_t> mask_, injected_;
};

}  // namespace tp
