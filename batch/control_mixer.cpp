// Control mixer: per-instance draws deciding agent vs demonstrator, and the demonstrator's noise.
#include "batch/control_mixer.h"

#include <cmath>
#include <stdexcept>
#include <string>
#include <string_view>
#include <type_traits>

#include "core/bytes.h"

namespace tp {
namespace {

constexpr uint64_t kSwitchStream = 0x5357;  // distinct purposes get distinct streams
constexpr uint64_t kInjectStream = 0x494E;

// Every number inside the range its field declares: a definition built in code, or a beta set
// later, is held to what the Config reader enforces.
void check_def(const ControlMixerDef& d) {
  visit_fields(d, [&](const char*, const char* key, const auto& v, auto lo, auto hi) {
    using V = std::decay_t<decltype(v)>;
    if constexpr (std::is_arithmetic_v<V>) {
      if (double(lo) != double(hi) && !(double(v) >= double(lo) && double(v) <= double(hi)))
        throw ConfigError(std::string("config key '") + key + "' = " + shortest_number(double(v)) +
                          " is out of range; allowed [" + shortest_number(double(lo)) + ", " +
                          shortest_number(double(hi)) + "]");
    }
  });
}

}  // namespace

ControlMixerDef read_control_mixer_def(const Config& c, const ControlMixerDef& defaults) {
  ControlMixerDef d = defaults;
  // beta is not an option of its own here (agent:iterate reads it): its key is left unread.
  visit_fields(d, [&](const char* name, const char* key, auto& v, auto lo, auto hi) {
    if (std::string_view(name) != "beta") read_field(c, key, v, lo, hi);
  });
  return d;
}

bool same_kind(const ControlMixerDef& a, const ControlMixerDef& b) {
#define TP_MIXER_SAME(type, name, key, init, lo, hi) \
  if (std::string_view(#name) != "beta" && !(a.name == b.name)) return false;
  TP_CONTROL_MIXER_FIELDS(TP_MIXER_SAME)
#undef TP_MIXER_SAME
  return true;
}

void write_control_mixer_def(ByteWriter& w, const ControlMixerDef& d) {
  visit_fields(d, [&](const char*, const char*, const auto& v, auto, auto) { put_field(w, v); });
}

ControlMixerDef read_control_mixer_def(ByteReader& r) {
  ControlMixerDef d;
  visit_fields(d, [&](const char*, const char*, auto& v, auto, auto) { get_field(r, v); });
  return d;
}

ControlMixer::ControlMixer(const DomainSpec& spec, int n, uint64_t seed, const ControlMixerDef& def)
    : def_(def), spec_(spec), n_(n), switch_rng_(n), inject_rng_(n), block_agent_(n, 1) {
  if (def_.demo_random_prob < 0) def_.demo_random_prob = spec.demo_random_prob;
  if (def_.demo_density < 0) def_.demo_density = spec.demo_density;
  if (def_.random_density < 0) def_.random_density = spec.random_density;
  check_def(def_);
  if (!(def_.demo_random_prob <= 1.0) || !(def_.demo_density > 0) || !(def_.random_density > 0)) {
    throw ConfigError(
        "config key 'demo_random_prob' must lie in [0, 1] and the densities in (0, inf)");
  }
  for (int i = 0; i < n; ++i) {
    switch_rng_[i] = Rng::stream(seed, static_cast<uint64_t>(i), kSwitchStream);
    inject_rng_[i] = Rng::stream(seed, static_cast<uint64_t>(i), kInjectStream);
  }
}

void ControlMixer::set_beta(double beta) {
  ControlMixerDef d = def_;
  d.beta = beta;
  check_def(d);
  def_.beta = beta;
}

bool ControlMixer::always_agent() const {
  return def_.variant != MixerVariant::fixed_step && def_.beta >= 1.0;
}

void ControlMixer::choose(const int64_t* step_in_episode, uint8_t* mask) {
  const double beta = def_.beta;
  if (def_.variant == MixerVariant::random_step) {
    if (beta >= 1.0) {
      for (int i = 0; i < n_; ++i) mask[i] = 1;
      return;
    }
    for (int i = 0; i < n_; ++i) mask[i] = switch_rng_[i].uniform() < beta ? 1 : 0;
  } else if (def_.variant == MixerVariant::random_block) {
    for (int i = 0; i < n_; ++i) {
      if (step_in_episode[i] % def_.block == 0) {
        block_agent_[i] = beta >= 1.0 ? 1 : (switch_rng_[i].uniform() < beta ? 1 : 0);
      }
      mask[i] = block_agent_[i];
    }
  } else {  // fixed_step
    const double T = static_cast<double>(spec_.max_episode_steps);
    if (def_.fixed_rule == FixedRule::paper) {
      const int64_t period = std::max<int64_t>(1, std::llround(beta * T));
      for (int i = 0; i < n_; ++i) mask[i] = (step_in_episode[i] % period) != 0 ? 1 : 0;
    } else {
      const int64_t prefix = static_cast<int64_t>(std::floor(beta * T));
      for (int i = 0; i < n_; ++i) mask[i] = step_in_episode[i] < prefix ? 1 : 0;
    }
  }
}

void ControlMixer::behave(const uint8_t* mask, float* demo_actions, float* demo_logp,
                          uint8_t* injected) {
  const int d = spec_.action.dim();
  const float logp_scripted = static_cast<float>(d * std::log(def_.demo_density));
  const float logp_random = static_cast<float>(d * std::log(def_.random_density));
  const auto& lo = spec_.action.low;
  const auto& hi = spec_.action.high;
  for (int i = 0; i < n_; ++i) {
    if (mask[i]) continue;
    float* a = demo_actions + static_cast<size_t>(i) * d;
    if (injected) injected[i] = 0;
    if (def_.demo_random_prob > 0.0 && inject_rng_[i].uniform() < def_.demo_random_prob) {
      if (injected) injected[i] = 1;
      // The whole action is replaced at once (phasing.md §2.2), uniformly over the action box.
      for (int k = 0; k < d; ++k) a[k] = lo[k] + (hi[k] - lo[k]) * inject_rng_[i].uniformf();
      demo_logp[i] = logp_random;
    } else {
      demo_logp[i] = logp_scripted;
    }
  }
}

// CMX2: the streams only; beta belongs to the definition the mixer is built with. CMX1 (before
// 2026-12-24) also held beta, and still loads.
constexpr uint32_t kStateTagV1 = 0x434D5831, kStateTag = 0x434D5832;

std::vector<uint8_t> ControlMixer::save_state() const {
  ByteWriter w;
  w.put<uint32_t>(kStateTag);
  w.put_vector(switch_rng_);
  w.put_vector(inject_rng_);
  w.put_vector(block_agent_);
  return w.take();
}

void ControlMixer::load_state(const std::vector<uint8_t>& bytes) {
  ByteReader r(bytes, "control mixer state");
  const uint32_t tag = r.get<uint32_t>();
  if (tag != kStateTag && tag != kStateTagV1)
    throw std::runtime_error("control mixer state: bad tag");
  const double beta = tag == kStateTagV1 ? r.get<double>() : def_.beta;
  auto s = r.get_vector<Rng>();
  auto j = r.get_vector<Rng>();
  auto b = r.get_vector<uint8_t>();
  r.expect_done();
  if (static_cast<int>(s.size()) != n_ || static_cast<int>(j.size()) != n_ ||
      static_cast<int>(b.size()) != n_) {
    throw std::runtime_error("control mixer state is for " + std::to_string(s.size()) +
                             " instances, this mixer has " + std::to_string(n_));
  }
  set_beta(beta);
  switch_rng_ = std::move(s);
  inject_rng_ = std::move(j);
  block_agent_ = std::move(b);
}

}  // namespace tp
