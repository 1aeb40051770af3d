// The built-in policies: scripted demonstrator (plain and with random injection), random, idle.
#include "batch/builtin_policies.h"

#include <stdexcept>

namespace tp {
namespace {

// Shared by the built-ins: spaces from the spec, no critic, no log_prob.
class BuiltinBase : public BatchPolicy {
 public:
  BuiltinBase(const DomainSpec& spec, int n) : spec_(spec), n_(n) {}
  int obs_dim() const override { return spec_.observation.dim(); }
  int act_dim() const override { return spec_.action.dim(); }
  bool uses_noise() const override { return false; }
  void value(const float* /*obs*/, int n, float* value) override {
    for (int i = 0; i < n; ++i) value[i] = 0.0f;
  }

 protected:
  void check_rows(int n) const {
    if (n != n_)
      throw std::invalid_argument("a built-in policy made for " + std::to_string(n_) +
                                  " instances was asked for " + std::to_string(n));
  }
  void zero(int n, float* logp, float* value) const {
    for (int i = 0; i < n; ++i) logp[i] = 0.0f, value[i] = 0.0f;
  }
  const DomainSpec& spec_;
  int n_;
};

class DemonstratorPolicy : public BuiltinBase {
 public:
  DemonstratorPolicy(Domain& d, int n, ThreadPool* pool)
      : BuiltinBase(d.spec(), n), domain_(d), pool_(pool) {}
  void act(const float* /*obs*/, int n, const float* /*noise*/, bool /*deterministic*/,
           float* action, float* logp, float* value) override {
    check_rows(n);
    if (pool_) {
      pool_->parallel_for(
          n, domain_.chunk(),
          [&](int, int begin, int end) { domain_.demonstrate(begin, end, action); },
          domain_.parallel_grain());
    } else {
      domain_.demonstrate(0, n, action);
    }
    zero(n, logp, value);
  }

 protected:
  Domain& domain_;
  ThreadPool* pool_;
};

class StochasticDemonstratorPolicy : public DemonstratorPolicy {
 public:
  StochasticDemonstratorPolicy(Domain& d, int n, uint64_t seed, double demo_random_prob,
                               ThreadPool* pool)
      : DemonstratorPolicy(d, n, pool),
        mixer_(d.spec(), n, seed, pure_demo(demo_random_prob)),
        mask_(n, 0) {}
  void act(const float* obs, int n, const float* noise, bool deterministic, float* action,
           float* logp, float* value) override {
    DemonstratorPolicy::act(obs, n, noise, deterministic, action, logp, value);
    mixer_.behave(mask_.data(), action, logp);
  }

 private:
  static ControlMixerDef pure_demo(double demo_random_prob) {
    ControlMixerDef d;
    d.beta = 0.0;
    d.demo_random_prob = demo_random_prob;
    return d;
  }
  ControlMixer mixer_;
  std::vector<uint8_t> mask_;  // all zero: the demonstrator acts everywhere
};

class RandomPolicy : public BuiltinBase {
 public:
  RandomPolicy(const DomainSpec& spec, int n, uint64_t seed) : BuiltinBase(spec, n), rng_(n) {
    for (int i = 0; i < n; ++i) rng_[i] = Rng::stream(seed, static_cast<uint64_t>(i), 0x4556);
  }
  void act(const float* /*obs*/, int n, const float* /*noise*/, bool /*deterministic*/,
           float* action, float* logp, float* value) override {
    check_rows(n);
    for (int i = 0; i < n; ++i) random_action(spec_, rng_[i], action + size_t(i) * act_dim());
    zero(n, logp, value);
  }

 private:
  std::vector<Rng> rng_;
};

class IdlePolicy : public BuiltinBase {
 public:
  using BuiltinBase::BuiltinBase;
  void act(const float* /*obs*/, int n, const float* /*noise*/, bool /*deterministic*/,
           float* action, float* logp, float* value) override {
    check_rows(n);
    for (int i = 0; i < n; ++i) idle_action(spec_, action + size_t(i) * act_dim());
    zero(n, logp, value);
  }
};

}  // namespace

void random_action(const DomainSpec& spec, Rng& rng, float* out) {
  const auto& lo = spec.action.low;
  const auto& hi = spec.action.high;
  for (int k = 0; k < spec.action.dim(); ++k) out[k] = lo[k] + (hi[k] - lo[k]) * rng.uniformf();
}

void idle_action(const DomainSpec& spec, float* out) {
  const auto& idle = spec.idle_action;
  for (int k = 0; k < spec.action.dim(); ++k)
    out[k] = idle.empty() ? 0.0f : idle[static_cast<size_t>(k)];
}

BuiltinPolicy builtin_policy_from_name(const std::string& name) {
  if (name == "demonstrator") return BuiltinPolicy::demonstrator;
  if (name == "stochastic_demonstrator") return BuiltinPolicy::stochastic_demonstrator;
  if (name == "random") return BuiltinPolicy::random;
  if (name == "idle") return BuiltinPolicy::idle;
  throw ConfigError("policy '" + name + "' is not one of " + builtin_policy_names());
}

const char* builtin_policy_name(BuiltinPolicy p) {
  switch (p) {
    case BuiltinPolicy::demonstrator:
      return "demonstrator";
    case BuiltinPolicy::stochastic_demonstrator:
      return "stochastic_demonstrator";
    case BuiltinPolicy::random:
      return "random";
    default:
      return "idle";
  }
}

bool is_builtin_policy_name(const std::string& name) {
  return name == "demonstrator" || name == "stochastic_demonstrator" || name == "random" ||
         name == "idle";
}

const char* builtin_policy_names() {
  return "demonstrator | stochastic_demonstrator | random | idle";
}

std::unique_ptr<BatchPolicy> make_builtin_policy(BuiltinPolicy kind, Domain& domain, int n,
                                                 uint64_t seed, ThreadPool* pool) {
  switch (kind) {
    case BuiltinPolicy::demonstrator:
      return std::make_unique<DemonstratorPolicy>(domain, n, pool);
    case BuiltinPolicy::stochastic_demonstrator:
      return std::make_unique<StochasticDemonstratorPolicy>(domain, n, seed, -1.0, pool);
    case BuiltinPolicy::random:
      return std::make_unique<RandomPolicy>(domain.spec(), n, seed);
    default:
      return std::make_unique<IdlePolicy>(domain.spec(), n);
  }
}

std::unique_ptr<BatchPolicy> make_stochastic_demonstrator(Domain& domain, int n, uint64_t seed,
                                                          double demo_random_prob,
                                                          ThreadPool* pool) {
  if (!(demo_random_prob >= 0.0 && demo_random_prob <= 1.0))
    throw ConfigError("the demonstrator's random-action probability must lie in [0, 1]");
  return std::make_unique<StochasticDemonstratorPolicy>(domain, n, seed, demo_random_prob, pool);
}

}  // namespace tp
