// The control mixer of temporal phasing: which instances the agent controls at each step.
#pragma once

#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "core/bytes.h"
#include "core/domain.h"
#include "core/fields.h"
#include "core/rng.h"

namespace tp {

// Variants of the paper (phasing.md §2.1):
//   random_step  V1: the agent acts with probability beta at every step;
//   random_block V2: at the first step of each m-step block (counted from episode start) one draw
//                    gives the whole block to the agent with probability beta;
//   fixed_step   V3: the demonstrator acts when t mod P == 0, P = max(1, round(beta * T)) (paper);
//                    rule "prefix": the agent acts on the first floor(beta * T) steps of an
//                    episode.
enum class MixerVariant { random_step, random_block, fixed_step };
enum class FixedRule { paper, prefix };
inline std::span<const char* const> field_names(MixerVariant) {
  static constexpr const char* names[] = {"random_step", "random_block", "fixed_step"};
  return names;
}
inline std::span<const char* const> field_names(FixedRule) {
  static constexpr const char* names[] = {"paper", "prefix"};
  return names;
}

// The definition's one field list (core/fields.h): X(type, member, config key, default, lo, hi).
// It drives the Config reader, the checkpoint codec and the comparison of two mixers' kinds.
// Enums are stored by name; lo/hi bound numbers only. beta is read apart (agent:iterate's own
// `beta` key).
#define TP_CONTROL_MIXER_FIELDS(X)                                                 \
  X(MixerVariant, variant, "mixer", MixerVariant::random_step, 0, 0)               \
  X(double, beta, "beta", 1.0, 0.0, 1.0) /* agent's share of control */            \
  X(int, block, "block", 4, 1, 1 << 20)  /* m for random_block */                  \
  X(FixedRule, fixed_rule, "fixed_rule", FixedRule::paper, 0, 0)                   \
  /* Stochastic demonstrator (random injection); < 0: the DomainSpec's constant */ \
  X(double, demo_random_prob, "demo_random_prob", -1.0, -1.0, 1.0)                 \
  X(double, demo_density, "demo_density", -1.0, -1.0, 1e6)                         \
  X(double, random_density, "random_density", -1.0, -1.0, 1e6)

struct ControlMixerDef {
  TP_CONTROL_MIXER_FIELDS(TP_FIELD_DECLARE)
};
TP_FIELD_VISITORS(ControlMixerDef, TP_CONTROL_MIXER_FIELDS)

// Every field but beta from `c` (keys as in TP_CONTROL_MIXER_FIELDS), each defaulting to
// `defaults`; beta is copied from `defaults`.
ControlMixerDef read_control_mixer_def(const Config& c, const ControlMixerDef& defaults);
// True when two definitions differ at most in beta (the same mixer, its share changed).
bool same_kind(const ControlMixerDef& a, const ControlMixerDef& b);
// Checkpoint codec: each field's bytes (core/fields.h put_field) in list order, without names
// (the format predates field records).
void write_control_mixer_def(ByteWriter& w, const ControlMixerDef& d);
ControlMixerDef read_control_mixer_def(ByteReader& r);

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
