// Control mixer: per-instance draws deciding agent vs demonstrator, and the demonstrator's noise.
#include "batch/control_mixer.h"

#include <cmath>
#include <stdexcept>
#include <string_view>

#include "core/bytes.h"

namespace tp {
namespace {

constexpr uint64_t kSwitchStream = 0x5357;  // distinct purposes get distinct streams
constexpr uint64_t kInjectStream = 0x494E;

void check_def(const ControlMixerDef& d) {
  if (!(d.beta >= 0.0 && d.beta <= 1.0)) {
    throw ConfigError("config key 'beta' = " + std::to_string(d.beta) +
                      " is out of range; allowed [0, 1]");
  }
  if (d.block < 1 || d.block > 1000000) {
    throw ConfigError("config key 'block' = " + std::to_string(d.block) +
                      " is out of range; allowed [1, 1000000]");
  }
}

// Per-type readers and codecs of the field list.
void read_field(const Config& c, const char* key, double& v, double lo, double hi) {
  v = c.number(key, v, lo, hi);
}
void read_field(const Config& c, const char* key, int& v, double lo, double hi) {
  v = static_cast<int>(c.integer(key, v, static_cast<int64_t>(lo), static_cast<int64_t>(hi)));
}
void read_field(const Config& c, const char* key, MixerVariant& v, double, double) {
  v = mixer_variant_from_name(
      c.choice(key, mixer_variant_name(v), {"random_step", "random_block", "fixed_step"}));
}
void read_field(const Config& c, const char* key, FixedRule& v, double, double) {
  v = fixed_rule_from_name(c.choice(key, fixed_rule_name(v), {"paper", "prefix"}));
}
void put_field(ByteWriter& w, double v) {
  w.put<double>(v);
}
void put_field(ByteWriter& w, int v) {
  w.put<int32_t>(v);
}
void put_field(ByteWriter& w, MixerVariant v) {
  w.put_string(mixer_variant_name(v));
}
void put_field(ByteWriter& w, FixedRule v) {
  w.put_string(fixed_rule_name(v));
}
void get_field(ByteReader& r, double& v) {
  v = r.get<double>();
}
void get_field(ByteReader& r, int& v) {
  v = r.get<int32_t>();
}
void get_field(ByteReader& r, MixerVariant& v) {
  v = mixer_variant_from_name(r.get_string());
}
void get_field(ByteReader& r, FixedRule& v) {
  v = fixed_rule_from_name(r.get_string());
}

}  // namespace

MixerVariant mixer_variant_from_name(const std::string& name) {
  if (name == "random_step") return MixerVariant::random_step;
  if (name == "random_block") return MixerVariant::random_block;
  if (name == "fixed_step") return MixerVariant::fixed_step;
  throw ConfigError("config key 'mixer' = '" + name +
                    "' is not allowed; choose one of random_step | random_block | fixed_step");
}
const char* mixer_variant_name(MixerVariant v) {
  switch (v) {
    case MixerVariant::random_step:
      return "random_step";
    case MixerVariant::random_block:
      return "random_block";
    default:
      return "fixed_step";
  }
}
FixedRule fixed_rule_from_name(const std::string& name) {
  if (name == "paper") return FixedRule::paper;
  if (name == "prefix") return FixedRule::prefix;
  throw ConfigError("config key 'fixed_rule' = '" + name +
                    "' is not allowed; choose one of paper | prefix");
}
const char* fixed_rule_name(FixedRule r) {
  return r == FixedRule::paper ? "paper" : "prefix";
}

ControlMixerDef read_control_mixer_def(const Config& c, const ControlMixerDef& defaults) {
  ControlMixerDef d = defaults;
  const double beta = d.beta;
#define TP_MIXER_READ(type, name, key, init, lo, hi) read_field(c, key, d.name, lo, hi);
  // beta is not an option of its own here: skip its key by reading it only if present below.
#define TP_MIXER_READ_NOT_BETA(type, name, key, init, lo, hi) \
  if (std::string_view(#name) != "beta") TP_MIXER_READ(type, name, key, init, lo, hi)
  TP_CONTROL_MIXER_FIELDS(TP_MIXER_READ_NOT_BETA)
#undef TP_MIXER_READ_NOT_BETA
#undef TP_MIXER_READ
  d.beta = beta;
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
#define TP_MIXER_PUT(type, name, key, init, lo, hi) put_field(w, d.name);
  TP_CONTROL_MIXER_FIELDS(TP_MIXER_PUT)
#undef TP_MIXER_PUT
}

ControlMixerDef read_control_mixer_def(ByteReader& r) {
  ControlMixerDef d;
#define TP_MIXER_GET(type, name, key, init, lo, hi) get_field(r, d.name);
  TP_CONTROL_MIXER_FIELDS(TP_MIXER_GET)
#undef TP_MIXER_GET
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

std::vector<uint8_t> ControlMixer::save_state() const {
  ByteWriter w;
  w.put<uint32_t>(0x434D5831);  // "CMX1"
  w.put<double>(def_.beta);
  w.put_vector(switch_rng_);
  w.put_vector(inject_rng_);
  w.put_vector(block_agent_);
  return w.take();
}

void ControlMixer::load_state(const std::vector<uint8_t>& bytes) {
  ByteReader r(bytes, "control mixer state");
  if (r.get<uint32_t>() != 0x434D5831) throw std::runtime_error("control mixer state: bad tag");
  const double beta = r.get<double>();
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
