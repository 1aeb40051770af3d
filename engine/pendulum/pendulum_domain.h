// Gymnasium's Pendulum-v1 as a tp::Domain: a small, well-known task on which the learners can be
// checked against rl-baselines3-zoo's published returns.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "core/config.h"
#include "core/domain.h"

namespace tp::pendulum {

constexpr int kObsDim = 3;  // cos th, sin th, thdot
constexpr int kActDim = 1;  // torque
// Gymnasium's constants (m, l, dt and the limits are not options there either).
constexpr double kMass = 1.0;
constexpr double kLength = 1.0;
constexpr double kDt = 0.05;
constexpr double kMaxSpeed = 8.0;
constexpr double kMaxTorque = 2.0;
constexpr int kDefaultMaxSteps = 200;  // the TimeLimit of gymnasium.make("Pendulum-v1")

// Options fixed at construction (config keys `g` and `max_steps`).
struct PendulumOptions {
  double g = 10.0;
  int max_steps = kDefaultMaxSteps;  // default of the per-instance parameter
};

// Reads and validates the pendulum keys of `config` (unknown keys are reported by make_domain).
PendulumOptions read_pendulum_options(const Config& config);

// Gymnasium's angle_normalize, ((x + pi) mod 2 pi) - pi, with NumPy's floored modulo, so the
// cost sees the same angle for any unwrapped th the state reaches.
double angle_normalize(double x);

// The scripted swing-up (demonstrate()): energy pumping at full torque, then a linear stabiliser
// within kCaptureAngle of the top. g is the domain's gravity.
double swing_up_torque(double th, double thdot, double g);
constexpr double kCaptureAngle = 0.5;

class PendulumDomain final : public Domain {
 public:
  PendulumDomain(int n, const PendulumOptions& options);

  const DomainSpec& spec() const override { return spec_; }
  int size() const override { return n_; }
  void reset(int i, uint64_t seed, float* obs) override;
  void step(int begin, int end, const float* act, float* obs, float* reward, uint8_t* terminated,
            uint8_t* truncated) override;
  void demonstrate(int begin, int end, float* act) override;
  void episode_info(int i, double* out) const override;
  void set_param(int i, const std::string& key, double value) override;
  double get_param(int i, const std::string& key) const override;
  std::vector<std::string> param_names() const override;
  std::vector<uint8_t> get_state(int i) const override;
  void set_state(int i, const std::vector<uint8_t>& state) override;

  const PendulumOptions& options() const { return opt_; }
  // The unwrapped state, as Gymnasium keeps it (th is never reduced to [-pi, pi)).
  double theta(int i) const { return th_[i]; }
  double theta_dot(int i) const { return thdot_[i]; }
  int steps(int i) const { return steps_[i]; }

 private:
  void observe(int i, float* obs) const;
  void check_instance(int i) const;

  int n_;
  PendulumOptions opt_;
  DomainSpec spec_;
  // Struct of arrays, one entry per instance.
  std::vector<double> th_, thdot_;
  std::vector<double> ret_;  // the episode's return: the sum of the float rewards step() gave
  std::vector<int32_t> steps_, max_steps_;
};

// Registry factory.
std::unique_ptr<Domain> make_pendulum_domain(int n, const Config& config);

}  // namespace tp::pendulum
