// The one interface through which the batched core drives any domain (tank, pick-and-place, slide).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"

namespace tp {

// A box-shaped space described by data: flat dimension plus per-entry bounds.
struct BoxSpace {
  std::vector<int> shape;  // e.g. {136} or {4, 34}; product == dim()
  std::vector<float> low, high;
  int dim() const {
    int d = 1;
    for (int s : shape) d *= s;
    return d;
  }
};

// Constant description of a domain instance family (its "env spec").
struct DomainSpec {
  std::string name;
  BoxSpace observation;
  BoxSpace action;
  int max_episode_steps = 0;  // time limit; reaching it raises `truncated`
  // Stochastic form of the demonstrator used by temporal phasing: with probability
  // demo_random_prob the whole action is replaced by a uniform draw over the action box.
  // The stored behaviour log-probability is act_dim*log(demo_density) for scripted actions and
  // act_dim*log(random_density) for random ones (constants of the original code; see phasing.md).
  double demo_random_prob = 0.0;
  double demo_density = 1.0;
  double random_density = 1.0;
  // Names of the per-episode statistics reported by episode_info() (e.g. "blue_captures").
  std::vector<std::string> episode_keys;
  // The "idle" policy's action: the action meaning "do nothing" in this domain (tank: zero speed,
  // zero turn, no fire = (-1, 0, -1); arm: no motion, fingers still = 0). Empty means all zeros.
  std::vector<float> idle_action;
  // Goal-conditioned domains: dimension of achieved/desired goal (0 = not goal-conditioned).
  // Their observation ends with the desired goal (its last goal_dim entries), so hindsight
  // relabelling rewrites those entries.
  int goal_dim = 0;
};

// N instances of one environment held in struct-of-arrays form.
//
// Threading contract: step() and demonstrate() are called concurrently on disjoint ranges
// [begin, end) whose bounds are multiples of chunk(); they may touch only those instances.
// Output pointers are the bases of full [N x dim] arrays; implementations write rows begin..end-1.
// Determinism contract: instance i's trajectory depends only on the seeds passed to reset(i, ...)
// and on the actions given to it, never on N, the range split or the thread count.
class Domain {
 public:
  virtual ~Domain() = default;

  virtual const DomainSpec& spec() const = 0;
  virtual int size() const = 0;
  // Ranges handed to step()/demonstrate() are aligned to this many instances (e.g. instances that
  // share one physics world). The batch pads nothing: size() is a multiple of chunk() or the last
  // chunk is short.
  virtual int chunk() const { return 1; }
  // The fewest instances worth handing to another thread in one step()/demonstrate()/reset()
  // call: a domain whose instance-step costs well under a microsecond sets it so that small
  // batches stay on one thread (a worker's wake-up costs about 10 us). Timing only: results do
  // not depend on the split (the determinism contract below).
  virtual int parallel_grain() const { return 1; }

  // Starts a new episode on instance i from `seed` and writes its first observation into row i
  // of `obs` (the base of the full [N x obs_dim] array, as for step()).
  virtual void reset(int i, uint64_t seed, float* obs) = 0;

  // Advances instances [begin, end) by one step. Actions arrive as given by the caller (possibly
  // outside the box or non-finite); the domain applies its documented sanitising rule.
  // terminated: a true terminal state; truncated: the time limit was reached.
  virtual void step(int begin, int end, const float* act, float* obs, float* reward,
                    uint8_t* terminated, uint8_t* truncated) = 0;

  // The deterministic scripted demonstrator's action for the current state of [begin, end),
  // already mapped into the action box. Stateful scripts advance their script state here, so the
  // batch calls it at most once per step per instance (every step while a demonstrator is in use).
  virtual void demonstrate(int begin, int end, float* act) = 0;

  // Per-episode statistics of instance i's current episode, in spec().episode_keys order.
  // The batch reads them right before an auto-reset.
  virtual void episode_info(int i, double* out) const = 0;

  // Runtime parameters a curriculum may change between steps (opponent skill, episode length...).
  // Throws ConfigError naming the key and its range for unknown keys or bad values.
  virtual void set_param(int i, const std::string& key, double value) = 0;
  virtual double get_param(int i, const std::string& key) const = 0;
  virtual std::vector<std::string> param_names() const = 0;

  // Full state of one instance (snapshot); set_state(i, get_state(i)) is an exact no-op.
  virtual std::vector<uint8_t> get_state(int i) const = 0;
  virtual void set_state(int i, const std::vector<uint8_t>& state) = 0;

  // Goal-conditioned access (only when spec().goal_dim > 0).
  virtual void achieved_goal(int /*i*/, float* /*out*/) const {}
  virtual void desired_goal(int /*i*/, float* /*out*/) const {}
  // Reward of n (achieved, desired) pairs, each row goal_dim floats; used for hindsight
  // relabelling.
  virtual void goal_reward(int /*n*/, const float* /*achieved*/, const float* /*desired*/,
                           float* /*reward*/) const {}
};

}  // namespace tp
