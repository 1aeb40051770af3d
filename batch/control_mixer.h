// The control mixer of temporal phasing: which instances the agent controls at each step.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "engine/core/domain.h"
#include "engine/core/rng.h"

namespace tp {

// Variants of the paper (phasing.md §2.1):
//   random_step  V1: the agent acts with probability beta at every step;
//   random_block V2: at the first step of each m-step block (counted from episode start) one draw
//                    gives the whole block to the agent with probability beta;
//   fixed_step   V3: the demonstrator acts when t mod P == 0, P = max(1, round(beta * T)) (paper);
//                    rule "prefix": the agent acts on the first floor(beta * T) steps of an
//                    episode.
struct ControlMixerDef {
  std::string variant = "random_step";  // random_step | random_block | fixed_step
  double beta = 1.0;                    // agent's share of control, [0, 1]
  int block = 4;                        // m for random_block
  std::string fixed_rule = "paper";     // paper | prefix
  // Stochastic demonstrator (random injection): defaults come from the DomainSpec.
  double demo_random_prob = -1.0;  // < 0: use DomainSpec::demo_random_prob
  double demo_density = -1.0;
  double random_density = -1.0;
};

class ControlMixer {
 public:
  ControlMixer(const DomainSpec& spec, int n, uint64_t seed, const ControlMixerDef& def);

  void set_beta(double beta);
  double beta() const { return def_.beta; }
  const ControlMixerDef& def() const { return def_; }

  // For step_in_episode[i] (0 for the first step of an episode), writes mask[i] = 1 when the
  // agent acts. Draws come from instance i's own stream.
  void choose(const int64_t* step_in_episode, uint8_t* mask);
  // Turns deterministic demonstrator actions into the behaviour policy's actions in place for the
  // rows where mask[i] == 0 (random injection), writing their behaviour log-probabilities and,
  // when `injected` is given, 1 for rows whose action was replaced by a random one, else 0.
  void behave(const uint8_t* mask, float* demo_actions, float* demo_logp,
              uint8_t* injected = nullptr);

  bool always_agent() const;  // true when no instance can ever be handed to the demonstrator

  std::vector<uint8_t> save_state() const;
  void load_state(const std::vector<uint8_t>& bytes);

 private:
  ControlMixerDef def_;
  DomainSpec spec_;
  int n_;
  std::vector<Rng> switch_rng_, inject_rng_;
  std::vector<uint8_t> block_agent_;
};

}  // namespace tp
