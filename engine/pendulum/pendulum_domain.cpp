// Pendulum-v1's dynamics, cost, reset distribution and time limit, the swing-up script, parameters
// and snapshots.
#include "engine/pendulum/pendulum_domain.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <numbers>

#include "core/rng.h"

namespace tp::pendulum {
namespace {

constexpr double kPi = std::numbers::pi;         // NumPy's np.pi, the same double
constexpr uint32_t kSnapshotMagic = 0x31444E50;  // "PND1"
// magic, th, thdot, return, steps, max_steps
constexpr size_t kSnapshotBytes = 4 + 3 * 8 + 2 * 4;
constexpr int kMaxStepsLimit = 100000;

// The project's rule for unchecked actions (as the tank and the arm): NaN becomes 0, then
// everything, +-Inf included, is clipped to the box. Gymnasium would let a NaN through np.clip
// and carry it in the state for the rest of the episode.
double sanitize(float a) {
  if (std::isnan(a)) return 0.0;
  return std::clamp(static_cast<double>(a), -kMaxTorque, kMaxTorque);
}

[[noreturn]] void bad_max_steps() {
  throw ConfigError("param 'max_steps' must be an integer in [1, " +
                    std::to_string(kMaxStepsLimit) + "]");
}

[[noreturn]] void unknown_param(const std::string& key) {
  throw ConfigError("unknown param '" + key + "' for domain pendulum; known params: max_steps");
}

}  // namespace

PendulumOptions read_pendulum_options(const Config& c) {
  PendulumOptions o;
  // Any g >= 0 is a pendulum (Gymnasium's own example uses 9.81); the bound only refuses typos.
  o.g = c.number("g", 10.0, 0.0, 100.0);
  o.max_steps = static_cast<int>(c.integer("max_steps", kDefaultMaxSteps, 1, kMaxStepsLimit));
  return o;
}

double angle_normalize(double x) {
  // NumPy's float remainder: fmod, moved into the divisor's sign; a zero remainder is +0.
  const double two_pi = 2.0 * kPi;
  double m = std::fmod(x + kPi, two_pi);
  if (m != 0.0) {
    if (m < 0.0) m += two_pi;
  } else {
    m = 0.0;
  }
  return m - kPi;
}

double swing_up_torque(double th, double thdot, double g) {
  const double a = 3.0 * g / (2.0 * kLength);          // angular acceleration per unit sin th
  const double b = 3.0 / (kMass * kLength * kLength);  // angular acceleration per unit torque
  const double t = angle_normalize(th);
  if (std::fabs(t) < kCaptureAngle) {
    // Linearised near the top, thdd = a t + b u; b k1 = 2a leaves a restoring stiffness of a,
    // and k2 = 2 damps it (damping ratio 0.77 at g = 10). Saturation limits what it can catch to
    // states the pumping brings in slowly, which is what the energy target below does.
    const double k1 = 2.0 * a / b, k2 = 2.0;
    return std::clamp(-(k1 * t + k2 * thdot), -kMaxTorque, kMaxTorque);
  }
  // E = thdot^2/2 + a (cos th - 1) is 0 upright at rest and dE/dt = b u thdot, so full torque
  // along the motion while E < 0 (against it while E > 0) drives E to the top's energy. A
  // pendulum at rest gets +2, so no start state is a fixed point of the script.
  const double energy = 0.5 * thdot * thdot + a * (std::cos(th) - 1.0);
  return energy * thdot <= 0.0 ? kMaxTorque : -kMaxTorque;
}

PendulumDomain::PendulumDomain(int n, const PendulumOptions& options) : n_(n), opt_(options) {
  if (n < 1) throw ConfigError("pendulum: instance count must be >= 1");
  spec_.name = "pendulum";
  spec_.observation = {{kObsDim},
                       {-1.0f, -1.0f, static_cast<float>(-kMaxSpeed)},
                       {1.0f, 1.0f, static_cast<float>(kMaxSpeed)}};
  spec_.action = {{kActDim}, {static_cast<float>(-kMaxTorque)}, {static_cast<float>(kMaxTorque)}};
  spec_.max_episode_steps = opt_.max_steps;
  // A deterministic script without random injection (as the arm's); a uniform action over
  // [-2, 2] has density 1/4.
  spec_.demo_random_prob = 0.0;
  spec_.demo_density = 1.0;
  spec_.random_density = 1.0 / (2.0 * kMaxTorque);
  // "score" is the return, so evaluations and curricula that read `score` see Gymnasium's number.
  spec_.episode_keys = {"score", "steps", "final_abs_angle"};
  spec_.idle_action = {0.0f};
  spec_.goal_dim = 0;
  th_.assign(n, 0.0);
  thdot_.assign(n, 0.0);
  ret_.assign(n, 0.0);
  steps_.assign(n, 0);
  max_steps_.assign(n, opt_.max_steps);
  for (int i = 0; i < n; ++i) reset(i, derive_seed(0, static_cast<uint64_t>(i)), nullptr);
}

void PendulumDomain::reset(int i, uint64_t seed, float* obs) {
  // Gymnasium's draw order: th ~ U[-pi, pi], then thdot ~ U[-1, 1] (one uniform over the box).
  Rng rng(seed);
  th_[i] = rng.uniform(-kPi, kPi);
  thdot_[i] = rng.uniform(-1.0, 1.0);
  ret_[i] = 0.0;
  steps_[i] = 0;
  if (obs) observe(i, obs);
}

void PendulumDomain::observe(int i, float* obs) const {
  float* row = obs + static_cast<size_t>(i) * kObsDim;
  row[0] = static_cast<float>(std::cos(th_[i]));
  row[1] = static_cast<float>(std::sin(th_[i]));
  row[2] = static_cast<float>(thdot_[i]);
}

void PendulumDomain::step(int begin, int end, const float* act, float* obs, float* reward,
                          uint8_t* terminated, uint8_t* truncated) {
  const double g = opt_.g, m = kMass, l = kLength, dt = kDt;
  for (int i = begin; i < end; ++i) {
    // Gymnasium's step, term for term and in its evaluation order. It is all double here;
    // depending on the NumPy version Gymnasium may round 3u and 0.001u^2 to float32 (the
    // action's type), a difference below 1e-7 of those terms.
    const double u = sanitize(act[static_cast<size_t>(i) * kActDim]);
    const double th = th_[i], thdot = thdot_[i];
    const double an = angle_normalize(th);
    const double cost = an * an + 0.1 * (thdot * thdot) + 0.001 * (u * u);
    double newthdot = thdot + (3 * g / (2 * l) * std::sin(th) + 3.0 / (m * l * l) * u) * dt;
    newthdot = std::clamp(newthdot, -kMaxSpeed, kMaxSpeed);
    th_[i] = th + newthdot * dt;
    thdot_[i] = newthdot;
    const float r = static_cast<float>(-cost);
    ret_[i] += r;  // as VecEnv sums the float rewards, so score equals the record's return
    steps_[i] += 1;
    reward[i] = r;
    terminated[i] = 0;  // Pendulum-v1 never terminates
    truncated[i] = steps_[i] >= max_steps_[i] ? 1 : 0;
    observe(i, obs);
  }
}

void PendulumDomain::demonstrate(int begin, int end, float* act) {
  for (int i = begin; i < end; ++i) {
    act[static_cast<size_t>(i) * kActDim] =
        static_cast<float>(swing_up_torque(th_[i], thdot_[i], opt_.g));
  }
}

void PendulumDomain::episode_info(int i, double* out) const {
  out[0] = ret_[i];
  out[1] = steps_[i];
  out[2] = std::fabs(angle_normalize(th_[i]));
}

void PendulumDomain::check_instance(int i) const {
  if (i < 0 || i >= n_) {
    throw ConfigError("pendulum: instance " + std::to_string(i) + " out of range [0, " +
                      std::to_string(n_ - 1) + "]");
  }
}

void PendulumDomain::set_param(int i, const std::string& key, double value) {
  check_instance(i);
  if (key != "max_steps") unknown_param(key);
  if (!(value >= 1 && value <= kMaxStepsLimit) || value != std::floor(value)) bad_max_steps();
  max_steps_[i] = static_cast<int32_t>(value);
}

double PendulumDomain::get_param(int i, const std::string& key) const {
  check_instance(i);
  if (key != "max_steps") unknown_param(key);
  return max_steps_[i];
}

std::vector<std::string> PendulumDomain::param_names() const {
  return {"max_steps"};
}

std::vector<uint8_t> PendulumDomain::get_state(int i) const {
  check_instance(i);
  // A fixed layout written in place (no growing buffer): magic, th, thdot, return, steps,
  // max_steps, host byte order.
  std::vector<uint8_t> out(kSnapshotBytes);
  size_t at = 0;
  auto put = [&](const auto& v) {
    std::memcpy(out.data() + at, &v, sizeof v);
    at += sizeof v;
  };
  put(kSnapshotMagic);
  put(th_[i]);
  put(thdot_[i]);
  put(ret_[i]);
  put(steps_[i]);
  put(max_steps_[i]);
  return out;
}

void PendulumDomain::set_state(int i, const std::vector<uint8_t>& state) {
  check_instance(i);
  if (state.size() != kSnapshotBytes) {
    throw ConfigError("pendulum snapshot has " + std::to_string(state.size()) +
                      " bytes; expected " + std::to_string(kSnapshotBytes));
  }
  size_t at = 0;
  auto get = [&](auto& v) {
    std::memcpy(&v, state.data() + at, sizeof v);
    at += sizeof v;
  };
  uint32_t magic = 0;
  get(magic);
  if (magic != kSnapshotMagic) throw ConfigError("not a pendulum snapshot");
  // Read and check everything before touching the instance, so a bad snapshot changes nothing.
  double th = 0, thdot = 0, ret = 0;
  int32_t steps = 0, max_steps = 0;
  get(th);
  get(thdot);
  get(ret);
  get(steps);
  get(max_steps);
  // |thdot| <= max_speed holds after every reset and step; a larger one is not a reachable state.
  if (!std::isfinite(th) || !std::isfinite(thdot) || std::fabs(thdot) > kMaxSpeed ||
      !std::isfinite(ret) || steps < 0 || max_steps < 1 || max_steps > kMaxStepsLimit) {
    throw ConfigError("pendulum snapshot holds invalid episode data");
  }
  th_[i] = th;
  thdot_[i] = thdot;
  ret_[i] = ret;
  steps_[i] = steps;
  max_steps_[i] = max_steps;
}

std::unique_ptr<Domain> make_pendulum_domain(int n, const Config& config) {
  return std::make_unique<PendulumDomain>(n, read_pendulum_options(config));
}

}  // namespace tp::pendulum
