// Small real tasks implementing tp::Domain, for PPO learning tests through the batched core.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>
#include <memory>
#include <string>
#include <vector>

#include "batch/policy.h"
#include "batch/vec_env.h"
#include "core/bytes.h"
#include "core/config.h"
#include "core/domain.h"
#include "core/rng.h"

namespace tp::testing {

// bandit:   obs s ~ U[-1, 1]^2, 2-D action, reward -|a - W s|^2, every episode one step.
// constant: obs (1), reward 1 per step, truncated after 10 steps (no time in the observation).
// reach:    obs (x, g) with g = +-0.8, x += 0.15 a; reward 1 and termination within 0.1 of g,
//           truncated after 20 steps. The demonstrator pushes towards g at full speed.
// far_reach: reach with steps of 0.05 a and 40 steps: the goal needs 14 or more full-speed steps
//           towards it, so undirected exploration (sigma = 1) practically never finds the reward.
// goal_walk: the arm tasks' goal convention in 1-D: obs (x, g), g ~ U[-1, 1], x += 0.05 a from 0,
//           reward 0 within 0.1 of g and -1 elsewhere, never terminal, truncated after 40 steps;
//           success = within 0.1 at the last step. Goal-conditioned (goal_dim 1: achieved x,
//           desired g, the observation's last entry).
enum class TinyKind { bandit, constant, reach, far_reach, goal_walk };

class TinyTask : public Domain {
 public:
  TinyTask(TinyKind kind, int n) : kind_(kind), s_(n) {
    spec_.name = kind == TinyKind::bandit      ? "bandit"
                 : kind == TinyKind::constant  ? "constant"
                 : kind == TinyKind::reach     ? "reach"
                 : kind == TinyKind::far_reach ? "far_reach"
                                               : "goal_walk";
    const int od = kind == TinyKind::constant ? 1 : 2;
    const int ad = kind == TinyKind::bandit ? 2 : 1;
    spec_.observation = BoxSpace{{od}, std::vector<float>(od, -2.f), std::vector<float>(od, 2.f)};
    spec_.action = BoxSpace{{ad}, std::vector<float>(ad, -1.f), std::vector<float>(ad, 1.f)};
    spec_.max_episode_steps =
        kind == TinyKind::bandit
            ? 1
            : (kind == TinyKind::constant ? 10 : (kind == TinyKind::reach ? 20 : 40));
    if (kind == TinyKind::goal_walk) spec_.max_episode_steps = 40;
    // The paper's stochastic-demonstrator convention: 20 % uniform injection, nominal densities.
    spec_.demo_random_prob = 0.2;
    spec_.demo_density = 0.8;
    spec_.random_density = 0.1;
    spec_.episode_keys = {"success"};
    if (kind == TinyKind::goal_walk) spec_.goal_dim = 1;
  }

  static constexpr float kW[2][2] = {{0.5f, -0.3f}, {0.2f, 0.4f}};

  const DomainSpec& spec() const override { return spec_; }
  int size() const override { return static_cast<int>(s_.size()); }

  void reset(int i, uint64_t seed, float* obs) override {
    State& s = s_[i];
    s = State{};
    s.rng = Rng(seed);
    if (kind_ == TinyKind::bandit) {
      s.x = float(s.rng.uniform(-1, 1));
      s.g = float(s.rng.uniform(-1, 1));
    } else if (kind_ == TinyKind::reach || kind_ == TinyKind::far_reach) {
      s.g = s.rng.uniform() < 0.5 ? -0.8f : 0.8f;
    } else if (kind_ == TinyKind::goal_walk) {
      s.g = float(s.rng.uniform(-1, 1));
    }
    write_obs(i, obs);
  }

  void step(int begin, int end, const float* act, float* obs, float* reward, uint8_t* terminated,
            uint8_t* truncated) override {
    for (int i = begin; i < end; ++i) {
      State& s = s_[i];
      const float* a = act + size_t(i) * spec_.action.dim();
      ++s.t;
      terminated[i] = truncated[i] = 0;
      if (kind_ == TinyKind::bandit) {
        const float e0 = a[0] - (kW[0][0] * s.x + kW[0][1] * s.g);
        const float e1 = a[1] - (kW[1][0] * s.x + kW[1][1] * s.g);
        reward[i] = -(e0 * e0 + e1 * e1);
        terminated[i] = 1;
      } else if (kind_ == TinyKind::constant) {
        reward[i] = 1.0f;
        truncated[i] = s.t >= 10;
      } else if (kind_ == TinyKind::goal_walk) {
        s.x = std::clamp(s.x + 0.05f * a[0], -1.2f, 1.2f);
        const bool at = std::abs(s.x - s.g) < 0.1f;
        reward[i] = at ? 0.0f : -1.0f;
        s.success = at;
        truncated[i] = s.t >= 40;
      } else {
        const bool far = kind_ == TinyKind::far_reach;
        s.x = std::clamp(s.x + (far ? 0.05f : 0.15f) * a[0], -1.2f, 1.2f);
        const bool hit = std::abs(s.x - s.g) < 0.1f;
        reward[i] = hit ? 1.0f : 0.0f;
        s.success = s.success || hit;
        terminated[i] = hit;
        truncated[i] = !hit && s.t >= (far ? 40 : 20);
      }
      write_obs(i, obs);
    }
  }

  void demonstrate(int begin, int end, float* act) override {
    for (int i = begin; i < end; ++i) {
      const State& s = s_[i];
      if (kind_ == TinyKind::goal_walk) {
        act[i] = std::clamp((s.g - s.x) / 0.05f, -1.0f, 1.0f);
      } else if (kind_ == TinyKind::reach || kind_ == TinyKind::far_reach) {
        act[i] = s.g > s.x ? 1.0f : -1.0f;
      } else {
        for (int k = 0; k < spec_.action.dim(); ++k) act[size_t(i) * spec_.action.dim() + k] = 0;
      }
    }
  }

  void achieved_goal(int i, float* out) const override { out[0] = s_[i].x; }
  void desired_goal(int i, float* out) const override { out[0] = s_[i].g; }
  void goal_reward(int n, const float* achieved, const float* desired,
                   float* reward) const override {
    for (int j = 0; j < n; ++j)
      reward[j] = std::abs(achieved[j] - desired[j]) < 0.1f ? 0.0f : -1.0f;
  }

  void episode_info(int i, double* out) const override { out[0] = s_[i].success ? 1.0 : 0.0; }
  void set_param(int, const std::string& key, double) override {
    throw ConfigError("tiny task has no parameter '" + key + "'");
  }
  double get_param(int, const std::string& key) const override {
    throw ConfigError("tiny task has no parameter '" + key + "'");
  }
  std::vector<std::string> param_names() const override { return {}; }
  std::vector<uint8_t> get_state(int i) const override {
    ByteWriter w;
    w.put(s_[i]);
    return w.take();
  }
  void set_state(int i, const std::vector<uint8_t>& b) override {
    ByteReader r(b, "tiny task state");
    s_[i] = r.get<State>();
    r.expect_done();
  }

 private:
  struct State {
    Rng rng;
    float x = 0, g = 0;
    int t = 0;
    bool success = false;
  };
  void write_obs(int i, float* obs) const {
    const State& s = s_[i];
    const int od = spec_.observation.dim();
    float* o = obs + size_t(i) * od;
    if (kind_ == TinyKind::constant) {
      o[0] = 1.0f;
    } else {
      o[0] = s.x;
      o[1] = s.g;
    }
  }
  TinyKind kind_;
  DomainSpec spec_;
  std::vector<State> s_;
};

inline std::unique_ptr<VecEnv> tiny_env(TinyKind kind, int n, int threads, uint64_t seed = 3) {
  return std::make_unique<VecEnv>(std::make_unique<TinyTask>(kind, n), seed, threads);
}

// Success (within 0.1 of the goal at the last step) of the deterministic policy on 64 fresh
// goal_walk episodes.
inline double goal_walk_success(BatchPolicy& policy) {
  auto env = tiny_env(TinyKind::goal_walk, 64, 1, 77);
  std::vector<float> a(64);
  for (int t = 0; t < 40; ++t) {
    policy.act(env->obs(), 64, nullptr, true, a.data(), nullptr, nullptr);
    env->step(a.data());
  }
  double success = 0;
  for (const auto& e : env->take_episodes()) success += e.info[0];
  return success / 64.0;
}

}  // namespace tp::testing
