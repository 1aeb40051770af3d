// SAIL (Zhu et al. 2020, self-adaptive imitation learning): TD3 learning from a teacher buffer
// that starts as the demonstrator's trajectories and takes in the agent's better ones, on the
// environment reward plus the imitation reward of a discriminator between teacher and agent.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "batch/vec_env.h"
#include "core/config.h"
#include "core/fields.h"
#include "core/rng.h"
#include "learners/adam.h"
#include "learners/normalizer.h"
#include "learners/off_policy_agent.h"
#include "learners/off_policy_extension.h"
#include "learners/sail_discriminator.h"
#include "learners/teacher_buffer.h"

namespace tp {

// SAIL's own options: X(type, member, config key, default, lo, hi). The agent's options
// (OffPolicyDef, TD3 underneath) carry the rest: demo_episodes is the number of teacher
// trajectories (the demonstrator's episodes it starts with; the paper's 50) and demo_batch the
// teacher rows of each batch while mixing. Numbers from the reference (td3/sail.py, its
// hyperparams/sail.yml and gail/adversary.py) unless noted; docs/learners.md has the details.
//   demo_buffer_size    teacher buffer capacity in transitions (the appendix: 50000 arm, 600000
//                       tank); demo_episodes whole episodes of the domain's time limit must fit
//   replace             a finished episode whose return beats the teacher buffer's lowest replaces
//                       that trajectory (the reference's 'adaptive')
//   mix_until_replaced  batches hold demo_batch teacher rows only until the first replacement,
//                       then the agent's buffer alone (the reference's 'dynamic')
//   disc_*              the discriminator: hidden tanh layers, Adam lr (the reference trains it at
//                       TD3's learning rate, 1e-3), batch per side, disc_steps steps every
//                       disc_every env steps (10 every 500), the entropy bonus (0.01), the gradient
//                       penalty weight (10), observations normalised by running statistics
//   imitation_coef / env_coef  reward = imitation_coef * (-log(1 - D + 1e-8)) + env_coef * r_env
//                       (the reference's 'return' combination: 0.1 and 1)
//   reward_low / high   the env's reward range per step (the arm's pick-and-place and slide: 0 and
//                       1; reach -1 and 0; the tank -1 and 1). taskphase.sail clips TD targets to
//                       the returns the training reward allows (sail_target_range) unless
//                       target_low / target_high are given; the reference does not clip
#define TP_SAIL_FIELDS(X)                                                          \
  X(int, demo_buffer_size, "demo_buffer_size", 50000, 1, 1 << 30)                  \
  X(bool, replace, "replace", true, 0, 0)                                          \
  X(bool, mix_until_replaced, "mix_until_replaced", true, 0, 0)                    \
  X(std::vector<int>, disc_hidden, "disc_hidden", (std::vector<int>{256, 256}), 1, 4096) \
  X(double, disc_lr, "disc_lr", 1e-3, 0.0, 1.0)                                    \
  X(int, disc_batch, "disc_batch", 256, 1, 1 << 20)                                \
  X(int, disc_every, "disc_every", 500, 1, 1 << 30)                                \
  X(int, disc_steps, "disc_steps", 10, 0, 1 << 20)                                 \
  X(double, disc_ent_coef, "disc_ent_coef", 0.01, 0.0, 1e3)                        \
  X(double, disc_grad_penalty, "disc_grad_penalty", 10.0, 0.0, 1e6)                \
  X(bool, disc_norm_obs, "disc_norm_obs", true, 0, 0)                              \
  X(double, imitation_coef, "imitation_coef", 0.1, 0.0, 1e6)                       \
  X(double, env_coef, "env_coef", 1.0, 0.0, 1e6)                                   \
  X(double, reward_low, "reward_low", 0.0, -1e9, 1e9)                              \
  X(double, reward_high, "reward_high", 1.0, -1e9, 1e9)                            \
  X(uint64_t, seed, nullptr, 1, 0, 0)

struct SailDef {
  TP_SAIL_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(SailDef, TP_SAIL_FIELDS)

// The agent's defaults under SAIL: TD3 (twin critics, policy_delay 2, target noise 0.2 clipped at
// 0.5, polyak 0.995 = tau 0.005, lr 1e-3, noise 0.1, one update per env step, 10000 random
// steps first: the reference's sail.yml) with the appendix's arm values: (256, 256, 256),
// gamma 0.98, buffer 1e6, batch 256 of which 128 from the teacher (the reference's half),
// 50 demonstrations.
OffPolicyDef sail_off_policy_defaults();
// Reads the agent's options (read_off_policy_def) and SAIL's over `d` and `s`; the caller rejects
// unknown keys. A target bound the config does not give is set from sail_target_range.
void read_sail_def(const Config& c, OffPolicyDef& d, SailDef& s);

// The discounted returns the training reward can reach, [min(0, lo), max(0, hi)] / (1 - gamma)
// with lo, hi the extremes of imitation_coef * (-log(1 - D + 1e-8)) + env_coef * r for D in
// [0, 1] and r in [reward_low, reward_high]: HER's clip to [0, 1/(1 - gamma)] for the arm's
// rewards {0, 1}, widened by the imitation reward (at most -log(1e-8) = 18.4 a step).
std::pair<double, double> sail_target_range(const OffPolicyDef& d, const SailDef& s);

// SAIL's part of the agent (an OffPolicyExtension): the teacher buffer, the discriminator and its
// reward. Collection, replay and TD3 stay the agent's.
class Sail : public OffPolicyExtension {
 public:
  // `agent` is the definition of the agent this extends; the env gives the sizes and time limit.
  Sail(const SailDef& def, const OffPolicyDef& agent, const VecEnv& env);

  const SailDef& def() const { return def_; }
  const TeacherBuffer& teacher() const { return teacher_; }
  TeacherBuffer& teacher() { return teacher_; }
  SailDiscriminator<float>& discriminator() { return disc_; }
  bool mixing() const { return mixing_; }
  int64_t replacements() const { return replacements_; }

  // OffPolicyExtension.
  bool has_demonstrations() const override { return teacher_.trajectories() > 0; }
  int64_t demonstrate(OffPolicyAgent& agent, VecEnv& env) override;
  void episode_stored(const ReplayBuffer& buffer, int instance, int64_t length) override;
  void before_updates(const ReplayBuffer& buffer, int64_t steps, bool learning) override;
  int batch_rows(int demo_batch) const override { return mixing_ ? demo_batch : 0; }
  void sample(int first, int count, Rng& rng, DdpgBatch& out) override;
  void rewrite_rewards(DdpgBatch& batch) override;
  void report(std::vector<std::pair<std::string, double>>& out) const override;

  // The discriminator's input for n rows of raw observations and scaled actions: a column each,
  // the normalised observation then the action ([od + ad] x n into x).
  void inputs(const float* obs, const float* act, int n, float* x) const;
  // -log(1 - D + 1e-8) of n rows.
  void imitation_rewards(const float* obs, const float* act, int n, double* out);
  // One discriminator step: disc_batch transitions of the agent's buffer against as many of the
  // teacher buffer's (both uniform), the observation statistics merged from both first.
  SailDiscLoss train_step(const ReplayBuffer& agent_buffer);

  // Teacher buffer, discriminator, Adam, statistics, stream, flags and counters.
  void save(ByteWriter& w) const;
  void load(ByteReader& r);

 private:
  void refresh_norm();

  SailDef def_;
  int obs_dim_ = 0, act_dim_ = 0, instances_ = 0, demo_episodes_ = 0;
  TeacherBuffer teacher_;
  SailDiscriminator<float> disc_;
  Adam<float> adam_;
  RunningMeanStd rms_;
  std::vector<float> offset_, scale_;  // normalised obs = (obs - offset) * scale
  Rng rng_;                            // discriminator batches and interpolation weights
  bool mixing_ = true;
  int64_t replacements_ = 0, offered_ = 0, disc_updates_ = 0;
  std::vector<uint8_t> partial_;  // instances whose running episode began under the demonstrator
  // The iteration's statistics (not saved: each iteration starts them afresh).
  SailDiscLoss disc_sum_;
  int disc_taken_ = 0;
  double imitation_sum_ = 0, train_sum_ = 0;
  int64_t reward_rows_ = 0;
  // Scratch.
  std::vector<float> obs_, act_, x_, inter_;
  std::vector<double> r_;
};

// The SAIL agent: an OffPolicyAgent with a Sail attached, and their checkpoint together.
class SailAgent {
 public:
  SailAgent(const OffPolicyDef& def, const SailDef& sail, VecEnv& env);
  static std::unique_ptr<SailAgent> load(const std::vector<uint8_t>& checkpoint, VecEnv& env);
  SailAgent(const SailAgent&) = delete;
  SailAgent& operator=(const SailAgent&) = delete;

  OffPolicyAgent& agent() { return *agent_; }
  const OffPolicyAgent& agent() const { return *agent_; }
  Sail& sail() { return *sail_; }
  const Sail& sail() const { return *sail_; }

  OffPolicyStats iterate(int64_t steps) { return agent_->iterate(steps); }

  // A "TSAI"-tagged, sealed checkpoint: SAIL's options, the agent's own checkpoint, SAIL's state.
  std::vector<uint8_t> checkpoint() const;

 private:
  SailAgent() = default;
  std::unique_ptr<OffPolicyAgent> agent_;
  std::unique_ptr<Sail> sail_;
};

// True when `bytes` start like a SAIL agent checkpoint.
bool looks_like_sail_checkpoint(const void* bytes, size_t size);

}  // namespace tp
