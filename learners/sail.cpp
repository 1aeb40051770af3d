// SAIL: the teacher buffer seeded by the demonstrator and fed by the agent, the discriminator's
// training and reward, and the SAIL agent's checkpoint.
#include "learners/sail.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "core/bytes.h"
#include "core/sealed.h"

namespace tp {
namespace {

constexpr uint32_t kSailMagic = 0x49415354;  // "TSAI"
constexpr uint32_t kSailVersion = 1;
constexpr uint32_t kSailStateTag = 0x4C494153;  // "SAIL"
// The reference's floor on the normalising standard deviation (mpi_running_mean_std.py:
// sqrt(max(var, 1e-2))), so a feature nearly constant in both buffers is not blown up.
constexpr double kVarFloor = 1e-2;

}  // namespace

OffPolicyDef sail_off_policy_defaults() {
  OffPolicyDef d = off_policy_defaults("td3");
  d.ddpg.hidden = {256, 256, 256};
  d.ddpg.gamma = 0.98;
  d.buffer_size = 1000000;
  d.batch = 256;
  d.demo_batch = 128;
  d.demo_episodes = 50;
  d.start_steps = 10000;
  d.noise = 0.1;
  d.updates_per_step = 1.0;
  return d;
}

void read_sail_def(const Config& c, OffPolicyDef& d, SailDef& s) {
  read_off_policy_def(c, d);
  read_config_fields(c, s);
  if (!(s.reward_low <= s.reward_high))
    throw ConfigError("config keys 'reward_low' = " + std::to_string(s.reward_low) +
                      " and 'reward_high' = " + std::to_string(s.reward_high) +
                      ": the low bound must not be above the high one");
  const auto [lo, hi] = sail_target_range(d, s);
  if (!c.has("target_low")) d.ddpg.target_low = lo;
  if (!c.has("target_high")) d.ddpg.target_high = hi;
  if (!(d.ddpg.target_low < d.ddpg.target_high))
    throw ConfigError("config keys 'target_low' = " + std::to_string(d.ddpg.target_low) +
                      " and 'target_high' = " + std::to_string(d.ddpg.target_high) +
                      " (SAIL's clip of the TD targets): the low bound must be below the high one");
  s.seed = derive_seed(d.seed, 0x5341494C);
}

std::pair<double, double> sail_target_range(const OffPolicyDef& d, const SailDef& s) {
  // The imitation reward at D = 0 (-log(1 + 1e-8), a hair below 0) and at D = 1.
  const double imit_lo = imitation_reward(-1e3), imit_hi = imitation_reward(1e3);
  const double lo = s.imitation_coef * imit_lo + s.env_coef * s.reward_low;
  const double hi = s.imitation_coef * imit_hi + s.env_coef * s.reward_high;
  // gamma = 1 bounds nothing but a side whose rewards are all 0 (the TD target's own limits).
  auto bound = [&](double r) {
    if (r == 0) return 0.0;
    if (d.ddpg.gamma >= 1) return r < 0 ? -1e30 : 1e30;
    return std::clamp(r / (1.0 - d.ddpg.gamma), -1e30, 1e30);
  };
  return {bound(std::min(0.0, lo)), bound(std::max(0.0, hi))};
}

Sail::Sail(const SailDef& def, const OffPolicyDef& agent, const VecEnv& env)
    : def_(def),
      obs_dim_(env.obs_dim()),
      act_dim_(env.act_dim()),
      instances_(env.size()),
      demo_episodes_(agent.demo_episodes) {
  if (agent.relabel_k > 0)
    throw ConfigError("config key 'relabel_k': SAIL does not relabel goals (set it to 0)");
  if (agent.demo_episodes < 1)
    throw ConfigError(
        "config key 'demo_episodes' must be >= 1 for SAIL: its teacher buffer starts as the "
        "demonstrator's trajectories");
  const int64_t T = env.spec().max_episode_steps;
  if (T < 1)
    throw ConfigError("SAIL needs a domain with a time limit; '" + env.spec().name + "' has none");
  if (def_.disc_hidden.empty()) throw ConfigError("config key 'disc_hidden' must list a layer");
  teacher_ = TeacherBuffer(obs_dim_, act_dim_, agent.demo_episodes, def_.demo_buffer_size);
  disc_ = SailDiscriminator<float>(obs_dim_ + act_dim_, def_.disc_hidden, agent.ddpg.precision);
  disc_.init(def_.seed);
  adam_ = Adam<float>(disc_.params().size());
  rms_ = RunningMeanStd(obs_dim_);
  refresh_norm();
  rng_ = Rng::stream(def_.seed, 0x4449, 0);
  mixing_ = agent.demo_batch > 0;
  partial_.assign(size_t(instances_), 0);
}

void Sail::refresh_norm() {
  offset_.assign(size_t(obs_dim_), 0.0f);
  scale_.assign(size_t(obs_dim_), 1.0f);
  if (!def_.disc_norm_obs) return;
  for (int k = 0; k < obs_dim_; ++k) {
    offset_[size_t(k)] = float(rms_.mean()[size_t(k)]);
    scale_[size_t(k)] = float(1.0 / std::sqrt(std::max(rms_.var()[size_t(k)], kVarFloor)));
  }
}

void Sail::inputs(const float* obs, const float* act, int n, float* x) const {
  const int od = obs_dim_, ad = act_dim_, in = od + ad;
  for (int j = 0; j < n; ++j) {
    float* col = x + size_t(j) * in;
    const float* o = obs + size_t(j) * od;
    for (int k = 0; k < od; ++k) col[k] = (o[k] - offset_[size_t(k)]) * scale_[size_t(k)];
    std::copy(act + size_t(j) * ad, act + size_t(j + 1) * ad, col + od);
  }
}

void Sail::imitation_rewards(const float* obs, const float* act, int n, double* out) {
  x_.resize(size_t(n) * (obs_dim_ + act_dim_));
  inputs(obs, act, n, x_.data());
  const float* z = disc_.logits(x_.data(), n);
  for (int j = 0; j < n; ++j) out[j] = imitation_reward(double(z[j]));
}

int64_t Sail::demonstrate(OffPolicyAgent& agent, VecEnv& env) {
  const int n = env.size(), od = obs_dim_, ad = act_dim_;
  std::vector<float> obs(size_t(n) * od), act(size_t(n) * ad), scaled(size_t(n) * ad);
  std::vector<Trajectory> running(static_cast<size_t>(n));
  // Whole episodes only, in the order they end (instance order within a step): an episode the
  // instance had begun before is not a demonstration, and one still running when enough are held
  // goes on under the agent, which then does not offer it either.
  std::vector<uint8_t> begun(static_cast<size_t>(n));
  for (int i = 0; i < n; ++i) begun[size_t(i)] = env.episode_step(i) > 0 ? 1 : 0;
  int64_t steps = 0;
  while (teacher_.trajectories() < demo_episodes_) {
    std::copy(env.obs(), env.obs() + size_t(n) * od, obs.begin());
    env.demonstrate(act.data());
    agent.to_scaled(act.data(), n, scaled.data());
    env.step(act.data());
    for (int i = 0; i < n; ++i) {
      const bool end = env.terminated()[i] || env.truncated()[i];
      const float* next = end ? env.final_obs() + size_t(i) * od : env.obs() + size_t(i) * od;
      Trajectory& t = running[size_t(i)];
      t.append(&obs[size_t(i) * od], &scaled[size_t(i) * ad], env.reward()[i], next,
               env.terminated()[i] != 0, od, ad);
      if (!end) continue;
      if (!begun[size_t(i)] && teacher_.trajectories() < demo_episodes_ &&
          !teacher_.offer(std::move(t)))
        throw std::logic_error("SAIL: a demonstration did not fit the teacher buffer");
      begun[size_t(i)] = 0;
      t = Trajectory{};
    }
    agent.learner().obs_normalizer().update(obs.data(), n, n);
    steps += n;
  }
  for (int i = 0; i < n; ++i) partial_[size_t(i)] = env.episode_step(i) > 0 ? 1 : 0;
  env.take_episodes();  // the demonstrator's episodes are not the agent's
  return steps;
}

void Sail::episode_stored(const ReplayBuffer& buffer, int instance, int64_t length) {
  if (partial_.at(size_t(instance))) {
    partial_[size_t(instance)] = 0;  // it began under the demonstrator: not the agent's own
    return;
  }
  if (!def_.replace) return;
  ++offered_;
  // The return first (in Trajectory::append's order), so a trajectory is copied only if taken.
  double ret = 0;
  for (int64_t k = buffer.size() - length; k < buffer.size(); ++k)
    ret += double(buffer.reward(buffer.index(k)));
  if (!teacher_.accepts(ret)) return;
  Trajectory t = Trajectory::newest(buffer, length);
  t.from_agent = true;
  if (!teacher_.offer(std::move(t))) return;
  ++replacements_;
  if (def_.mix_until_replaced) mixing_ = false;
}

SailDiscLoss Sail::train_step(const ReplayBuffer& agent_buffer) {
  const int M = def_.disc_batch, od = obs_dim_, ad = act_dim_, in = od + ad;
  if (agent_buffer.size() < 1 || teacher_.size() < 1)
    throw std::logic_error("SAIL: a discriminator step needs both buffers filled");
  obs_.resize(size_t(2 * M) * od);
  act_.resize(size_t(2 * M) * ad);
  for (int r = 0; r < M; ++r) {
    const int64_t i = agent_buffer.sample_index(rng_);
    std::memcpy(&obs_[size_t(r) * od], agent_buffer.obs(i), sizeof(float) * od);
    std::memcpy(&act_[size_t(r) * ad], agent_buffer.act(i), sizeof(float) * ad);
  }
  teacher_.sample_obs_act(M, rng_, &obs_[size_t(M) * od], &act_[size_t(M) * ad]);
  if (def_.disc_norm_obs) {
    rms_.update(obs_.data(), 2 * M);
    refresh_norm();
  }
  x_.resize(size_t(2 * M) * in);
  inputs(obs_.data(), act_.data(), 2 * M, x_.data());
  // The penalty's points: agent column j blended with teacher column j at a fresh uniform weight.
  inter_.resize(size_t(M) * in);
  for (int j = 0; j < M; ++j) {
    const float u = float(rng_.uniform());
    const float* a = &x_[size_t(j) * in];
    const float* t = &x_[size_t(M + j) * in];
    float* o = &inter_[size_t(j) * in];
    for (int k = 0; k < in; ++k) o[k] = u * a[k] + (1.0f - u) * t[k];
  }
  const SailDiscLoss L =
      disc_.loss_and_grad(x_.data(), M, inter_.data(), def_.disc_ent_coef, def_.disc_grad_penalty);
  // TensorFlow's Adam defaults, as the reference's optimizer.
  adam_.step(disc_.params().data(), disc_.grads().data(), 1.0,
             AdamDef{def_.disc_lr, 0.9, 0.999, 1e-8});
  ++disc_updates_;
  if (!std::isfinite(L.total))
    throw std::runtime_error("SAIL discriminator step " + std::to_string(disc_updates_) +
                             ": the loss is not finite; lower disc_lr");
  return L;
}

void Sail::before_updates(const ReplayBuffer& buffer, int64_t steps, bool learning) {
  disc_sum_ = SailDiscLoss{};
  disc_taken_ = 0;
  imitation_sum_ = train_sum_ = 0;
  reward_rows_ = 0;
  if (!learning) return;
  // disc_steps every disc_every env steps, taken together before the iteration's TD3 updates.
  const int64_t k = std::llround(double(steps) * def_.disc_steps / def_.disc_every);
  for (int64_t s = 0; s < k; ++s) {
    const SailDiscLoss L = train_step(buffer);
    disc_sum_.total += L.total;
    disc_sum_.bce_agent += L.bce_agent;
    disc_sum_.bce_teacher += L.bce_teacher;
    disc_sum_.entropy += L.entropy;
    disc_sum_.penalty += L.penalty;
    disc_sum_.acc_agent += L.acc_agent;
    disc_sum_.acc_teacher += L.acc_teacher;
    disc_sum_.logit_agent += L.logit_agent;
    disc_sum_.logit_teacher += L.logit_teacher;
    ++disc_taken_;
  }
}

void Sail::sample(int first, int count, Rng& rng, DdpgBatch& out) {
  teacher_.sample(first, count, rng, out);
}

void Sail::rewrite_rewards(DdpgBatch& b) {
  r_.resize(size_t(b.B));
  imitation_rewards(b.obs.data(), b.act.data(), b.B, r_.data());
  for (int j = 0; j < b.B; ++j) {
    const double r =
        def_.imitation_coef * r_[size_t(j)] + def_.env_coef * double(b.reward[size_t(j)]);
    imitation_sum_ += r_[size_t(j)];
    train_sum_ += r;
    b.reward[size_t(j)] = float(r);
  }
  reward_rows_ += b.B;
}

void Sail::report(std::vector<std::pair<std::string, double>>& out) const {
  const double D = disc_taken_ > 0 ? double(disc_taken_) : 1.0;
  const double R = reward_rows_ > 0 ? double(reward_rows_) : 1.0;
  out.emplace_back("disc_loss", disc_sum_.total / D);
  out.emplace_back("disc_bce_agent", disc_sum_.bce_agent / D);
  out.emplace_back("disc_bce_teacher", disc_sum_.bce_teacher / D);
  out.emplace_back("disc_entropy", disc_sum_.entropy / D);
  out.emplace_back("disc_penalty", disc_sum_.penalty / D);
  out.emplace_back("disc_acc_agent", disc_sum_.acc_agent / D);
  out.emplace_back("disc_acc_teacher", disc_sum_.acc_teacher / D);
  out.emplace_back("disc_acc", 0.5 * (disc_sum_.acc_agent + disc_sum_.acc_teacher) / D);
  out.emplace_back("disc_logit_agent", disc_sum_.logit_agent / D);
  out.emplace_back("disc_logit_teacher", disc_sum_.logit_teacher / D);
  out.emplace_back("disc_steps", double(disc_taken_));
  out.emplace_back("disc_updates", double(disc_updates_));
  out.emplace_back("imitation_reward_mean", imitation_sum_ / R);
  out.emplace_back("train_reward_mean", train_sum_ / R);
  out.emplace_back("teacher_size", double(teacher_.size()));
  out.emplace_back("teacher_episodes", double(teacher_.trajectories()));
  out.emplace_back("teacher_worst_return", teacher_.worst_return());
  out.emplace_back("teacher_mean_return", teacher_.mean_return());
  out.emplace_back("teacher_from_agent", double(teacher_.from_agent()));
  out.emplace_back("teacher_replacements", double(replacements_));
  out.emplace_back("teacher_offered", double(offered_));
  out.emplace_back("teacher_mixing", mixing_ ? 1.0 : 0.0);
}

void Sail::save(ByteWriter& w) const {
  w.put<uint32_t>(kSailStateTag);
  teacher_.save(w);
  w.put_vector(disc_.params());
  w.put_vector(adam_.m());
  w.put_vector(adam_.v());
  w.put<int64_t>(adam_.steps());
  rms_.save(w);
  w.put<Rng>(rng_);
  w.put<uint8_t>(mixing_ ? 1 : 0);
  w.put<int64_t>(replacements_);
  w.put<int64_t>(offered_);
  w.put<int64_t>(disc_updates_);
  w.put_vector(partial_);
}

void Sail::load(ByteReader& r) {
  if (r.get<uint32_t>() != kSailStateTag) throw std::runtime_error("SAIL state: bad tag");
  teacher_.load(r);
  auto get_same = [&](std::vector<float>& v, const char* what) {
    std::vector<float> in = r.get_vector<float>();
    if (in.size() != v.size())
      throw std::runtime_error(std::string("SAIL state: ") + what + " has the wrong size");
    v = std::move(in);
  };
  get_same(disc_.params(), "discriminator");
  get_same(adam_.m(), "discriminator Adam m");
  get_same(adam_.v(), "discriminator Adam v");
  adam_.set_steps(r.get<int64_t>());
  rms_.load(r);
  if (rms_.dim() != obs_dim_) throw std::runtime_error("SAIL state: statistics of another size");
  refresh_norm();
  rng_ = r.get<Rng>();
  mixing_ = r.get<uint8_t>() != 0;
  replacements_ = r.get<int64_t>();
  offered_ = r.get<int64_t>();
  disc_updates_ = r.get<int64_t>();
  std::vector<uint8_t> partial = r.get_vector<uint8_t>();
  if (partial.size() != size_t(instances_))
    throw std::runtime_error("SAIL state: made for " + std::to_string(partial.size()) +
                             " instances, this env has " + std::to_string(instances_));
  partial_ = std::move(partial);
}

namespace {

// A new run fills the teacher buffer with demo_episodes whole episodes of env's horizon; a loaded
// checkpoint's buffer is already filled, and the env it is loaded into (e.g. an evaluation's
// longer games) does not refill it, so only a new run checks the capacity.
void check_teacher_capacity(const SailDef& sail, const OffPolicyDef& def, const VecEnv& env) {
  const int64_t T = env.spec().max_episode_steps;
  const int64_t need = int64_t(def.demo_episodes) * T;
  if (need <= sail.demo_buffer_size) return;
  throw ConfigError("config key 'demo_buffer_size' = " + std::to_string(sail.demo_buffer_size) +
                    " cannot hold the teacher buffer's " + std::to_string(def.demo_episodes) +
                    " whole trajectories of up to " + std::to_string(T) + " steps ('" +
                    env.spec().name + "' episodes) = " + std::to_string(need) +
                    " transitions; raise demo_buffer_size to " + std::to_string(need) +
                    " or lower demo_episodes to " + std::to_string(sail.demo_buffer_size / T));
}

}  // namespace

SailAgent::SailAgent(const OffPolicyDef& def, const SailDef& sail, VecEnv& env)
    : agent_(std::make_unique<OffPolicyAgent>(def, env)),
      sail_(std::make_unique<Sail>(sail, def, env)) {
  check_teacher_capacity(sail, def, env);
  agent_->set_extension(sail_.get());
}

std::vector<uint8_t> SailAgent::checkpoint() const {
  ByteWriter w;
  w.put<uint32_t>(kSailMagic);
  w.put<uint32_t>(kSailVersion);
  write_field_record(w, sail_->def());
  w.put_vector(agent_->checkpoint());
  sail_->save(w);
  return seal(w.bytes());
}

std::unique_ptr<SailAgent> SailAgent::load(const std::vector<uint8_t>& bytes, VecEnv& env) {
  const Unsealed u = unseal(bytes.data(), bytes.size(), "SAIL checkpoint");
  ByteReader r(u.data, u.size, "SAIL checkpoint");
  if (r.get<uint32_t>() != kSailMagic) throw std::runtime_error("not a taskphase SAIL checkpoint");
  const uint32_t version = r.get<uint32_t>();
  if (version != kSailVersion)
    throw std::runtime_error("SAIL checkpoint version " + std::to_string(version) +
                             " is not supported (expected " + std::to_string(kSailVersion) + ")");
  SailDef def;
  read_field_record(r, def, "SAIL checkpoint: options");
  if (def.disc_hidden.empty() || def.disc_hidden.size() > 16 || def.disc_batch < 1 ||
      def.disc_every < 1 || def.demo_buffer_size < 1)
    throw std::runtime_error("SAIL checkpoint: options out of range (damaged file?)");
  for (int h : def.disc_hidden)
    if (h < 1 || h > 4096) throw std::runtime_error("SAIL checkpoint: layer width out of range");
  std::unique_ptr<SailAgent> a(new SailAgent());
  a->agent_ = OffPolicyAgent::load(r.get_vector<uint8_t>(), env);
  a->sail_ = std::make_unique<Sail>(def, a->agent_->def(), env);
  a->sail_->load(r);
  r.expect_done();
  a->agent_->set_extension(a->sail_.get());
  return a;
}

bool looks_like_sail_checkpoint(const void* bytes, size_t size) {
  try {
    const Unsealed u = unseal(bytes, size, "SAIL checkpoint");
    if (u.size < 4) return false;
    uint32_t magic;
    std::memcpy(&magic, u.data, 4);
    return magic == kSailMagic;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace tp
