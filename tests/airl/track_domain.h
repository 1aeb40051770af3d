// The 1-D expert task of learners.md §10.4 as a real Domain: the demonstrator acts a = 0.5·s.
#pragma once

#include <algorithm>
#include <cmath>

#include "core/bytes.h"
#include "core/domain.h"
#include "core/rng.h"

namespace tp::testing {

// State x in [-2, 2], start uniform; action a in [-1, 1] (non-finite -> 0); x' = clip(x - a +
// 0.05·noise). The demonstrator's a = 0.5·x halves x every step, so its states gather near 0 while
// a random policy diffuses over the interval. Reward -|a - 0.5·x|. Episodes are truncated after
// `limit` steps; with `terminate_at` > 0 reaching |x| >= terminate_at is a true terminal state.
class TrackDomain : public Domain {
 public:
  // With silent = true the target reward is 0, so a learner sees only the reward it is given.
  TrackDomain(int n, int limit, double terminate_at = 0.0, bool silent = false)
      : n_(n), terminate_at_(terminate_at), silent_(silent), x_(n), t_(n), rng_(n) {
    spec_.name = "track";
    spec_.observation = {{1}, {-2.f}, {2.f}};
    spec_.action = {{1}, {-1.f}, {1.f}};
    spec_.max_episode_steps = limit;
  }
  const DomainSpec& spec() const override { return spec_; }
  int size() const override { return n_; }
  void reset(int i, uint64_t seed, float* obs) override {
    rng_[i] = Rng(seed);
    x_[i] = rng_[i].uniform(-2.0, 2.0);
    t_[i] = 0;
    obs[i] = static_cast<float>(x_[i]);
  }
  void step(int b, int e, const float* act, float* obs, float* reward, uint8_t* term,
            uint8_t* trunc) override {
    for (int i = b; i < e; ++i) {
      double a = act[i];
      if (!std::isfinite(a)) a = 0.0;
      a = std::clamp(a, -1.0, 1.0);
      reward[i] = silent_ ? 0.0f : static_cast<float>(-std::fabs(a - 0.5 * x_[i]));
      x_[i] = std::clamp(x_[i] - a + 0.05 * rng_[i].normal(), -2.0, 2.0);
      ++t_[i];
      term[i] = terminate_at_ > 0 && std::fabs(x_[i]) >= terminate_at_;
      trunc[i] = !term[i] && t_[i] >= spec_.max_episode_steps;
      obs[i] = static_cast<float>(x_[i]);
    }
  }
  void demonstrate(int b, int e, float* act) override {
    for (int i = b; i < e; ++i) act[i] = static_cast<float>(0.5 * x_[i]);
  }
  void episode_info(int, double*) const override {}
  void set_param(int, const std::string& key, double) override {
    throw ConfigError("unknown parameter '" + key + "'");
  }
  double get_param(int, const std::string& key) const override {
    throw ConfigError("unknown parameter '" + key + "'");
  }
  std::vector<std::string> param_names() const override { return {}; }
  std::vector<uint8_t> get_state(int i) const override {
    ByteWriter w;
    w.put(x_[i]);
    w.put(t_[i]);
    w.put(rng_[i]);
    return w.take();
  }
  void set_state(int i, const std::vector<uint8_t>& s) override {
    ByteReader r(s);
    x_[i] = r.get<double>();
    t_[i] = r.get<int>();
    rng_[i] = r.get<Rng>();
  }

 private:
  DomainSpec spec_;
  int n_;
  double terminate_at_;
  bool silent_;
  std::vector<double> x_;
  std::vector<int> t_;
  std::vector<Rng> rng_;
};

}  // namespace tp::testing
