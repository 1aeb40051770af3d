// A tiny real domain for testing the batched core's mechanics: a 1-D walk with random steps.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstring>

#include "core/bytes.h"
#include "core/domain.h"
#include "core/rng.h"

namespace tp::testing {

// State x in R, per-instance RNG; action a in [-1, 1] moves x by a plus noise; reward -|x|.
// Terminates when |x| > 5 (a true terminal state), truncates after `limit` steps. The observation
// is (x, t / limit). The demonstrator pushes x toward 0.
class WalkDomain : public Domain {
 public:
  WalkDomain(int n, int limit) : n_(n), x_(n), t_(n), rng_(n), demo_calls_(n, 0) {
    spec_.name = "walk";
    spec_.observation = {{2}, {-10.f, 0.f}, {10.f, 1.f}};
    spec_.action = {{1}, {-1.f}, {1.f}};
    spec_.max_episode_steps = limit;
    spec_.episode_keys = {"final_x"};
    spec_.demo_random_prob = 0.2;
    spec_.demo_density = 0.8;
    spec_.random_density = 0.5;
  }
  const DomainSpec& spec() const override { return spec_; }
  int size() const override { return n_; }
  void reset(int i, uint64_t seed, float* obs) override {
    rng_[i] = Rng(seed);
    x_[i] = rng_[i].uniform(-1.0, 1.0);
    t_[i] = 0;
    write(i, obs);
  }
  void step(int b, int e, const float* act, float* obs, float* reward, uint8_t* term,
            uint8_t* trunc) override {
    for (int i = b; i < e; ++i) {
      float a = act[i];
      if (!std::isfinite(a)) a = 0.f;
      a = std::clamp(a, -1.f, 1.f);
      x_[i] += a + 0.1 * rng_[i].normal();
      ++t_[i];
      reward[i] = static_cast<float>(-std::fabs(x_[i]));
      term[i] = std::fabs(x_[i]) > 5.0;
      trunc[i] = !term[i] && t_[i] >= spec_.max_episode_steps;
      write(i, obs);
    }
  }
  void demonstrate(int b, int e, float* act) override {
    for (int i = b; i < e; ++i) {
      act[i] = static_cast<float>(std::clamp(-x_[i], -1.0, 1.0));
      ++demo_calls_[i];
    }
  }
  void episode_info(int i, double* out) const override { out[0] = x_[i]; }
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
  int demo_calls(int i) const { return demo_calls_[i]; }

 private:
  void write(int i, float* obs) const {
    obs[2 * i] = static_cast<float>(x_[i]);
    obs[2 * i + 1] = static_cast<float>(t_[i]) / spec_.max_episode_steps;
  }
  DomainSpec spec_;
  int n_;
  std::vector<double> x_;
  std::vector<int> t_;
  std::vector<Rng> rng_;
  std::vector<int> demo_calls_;
};

}  // namespace tp::testing
