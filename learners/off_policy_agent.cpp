// OffPolicyAgent: exploration, the replay and demonstration buffers, the update loop and the
// checkpoint of the DDPG/TD3/HER learners.
#include "learners/off_policy_agent.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "core/bytes.h"
#include "core/sealed.h"

namespace tp {
namespace {

constexpr uint32_t kOffMagic = 0x46464F54;  // "TOFF"
constexpr uint32_t kOffVersion = 2;         // 2: demonstration states (1 is read too)

double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

}  // namespace

OffPolicyDef off_policy_defaults(const std::string& algo) {
  OffPolicyDef d;
  if (algo == "ddpg") return d;
  if (algo == "td3") {
    d.ddpg.twin = true;
    d.ddpg.policy_delay = 2;
    d.ddpg.target_noise = 0.2;
    return d;
  }
  if (algo == "her") {
    // OpenAI baselines' HER with demonstrations (her/experiment/config.py, its demo settings).
    d.ddpg.hidden = {256, 256, 256};
    d.ddpg.gamma = 0.98;  // 1 - 1/T for the arm's 50-step episodes
    d.ddpg.polyak = 0.95;
    d.ddpg.actor_lr = d.ddpg.critic_lr = 1e-3;
    d.ddpg.action_l2 = 1.0;
    // The reference's clip of the returns, for the arm's rewards {0, 1} instead of its {-1, 0}.
    d.ddpg.target_low = 0.0;
    d.ddpg.target_high = 1.0 / (1.0 - d.ddpg.gamma);
    d.ddpg.normalize_obs = true;
    d.ddpg.obs_clip = 5.0;
    d.ddpg.q_coef = 0.001;
    d.ddpg.bc_coef = 0.0078;
    d.ddpg.q_filter = true;
    d.batch = 1024;
    d.demo_batch = 128;
    d.demo_episodes = 100;
    d.relabel_k = 4;
    d.noise = 0.1;
    d.random_eps = 0.1;
    d.updates_per_step = 0.4;  // 40 batches per cycle of 2 episodes x 50 steps
    d.target_sync = TargetSync::per_iteration;
    return d;
  }
  throw ConfigError("unknown off-policy algorithm '" + algo + "'; known: ddpg, td3, her");
}

void read_off_policy_def(const Config& c, OffPolicyDef& d) {
  read_ddpg_def(c, d.ddpg);
  read_config_fields(c, d);
  if (d.demo_batch >= d.batch)
    throw ConfigError("config key 'demo_batch' = " + std::to_string(d.demo_batch) +
                      " must be smaller than 'batch' = " + std::to_string(d.batch));
  if (d.demo_batch > 0 && d.demo_episodes == 0)
    throw ConfigError("config key 'demo_batch' needs 'demo_episodes' > 0 to draw from");
  if (d.demo_resets > 0 && d.demo_episodes == 0)
    throw ConfigError("config key 'demo_resets' needs 'demo_episodes' > 0 to start from");
  d.ddpg.seed = derive_seed(d.seed, 0x44445047);
}

OffPolicyAgent::OffPolicyAgent(const OffPolicyDef& def, VecEnv& env) : def_(def), env_(&env) {
  const BoxSpace& box = env.spec().action;
  scale_.resize(env.act_dim());
  offset_.resize(env.act_dim());
  for (int k = 0; k < env.act_dim(); ++k) {
    const double lo = box.low.at(k), hi = box.high.at(k);
    if (!std::isfinite(lo) || !std::isfinite(hi) || !(hi > lo))
      throw ConfigError("off-policy learners need a bounded action box; dimension " +
                        std::to_string(k) + " is [" + std::to_string(lo) + ", " +
                        std::to_string(hi) + "]");
    scale_[k] = float((hi - lo) / 2);
    offset_[k] = float((hi + lo) / 2);
  }
  const int gd = env.goal_dim();
  if (def_.relabel_k > 0 && gd == 0)
    throw ConfigError("config key 'relabel_k' needs a goal-conditioned domain; '" +
                      env.spec().name + "' has no goals");
  def_.ddpg.obs_dim = env.obs_dim();
  def_.ddpg.act_dim = env.act_dim();
  ddpg_ = std::make_unique<Ddpg>(def_.ddpg);
  buffer_ = ReplayBuffer({env.obs_dim(), env.act_dim(), gd, env.size(), def_.buffer_size});
  explore_rng_ = Rng::stream(def_.seed, 0x4558, 0);
  sample_rng_ = Rng::stream(def_.seed, 0x5350, 0);
}

void OffPolicyAgent::to_env(const float* a, int n, float* out) const {
  const int ad = env_->act_dim();
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < ad; ++k)
      out[size_t(j) * ad + k] = offset_[size_t(k)] + scale_[size_t(k)] * a[size_t(j) * ad + k];
}

void OffPolicyAgent::to_scaled(const float* a, int n, float* out) const {
  const int ad = env_->act_dim();
  for (int j = 0; j < n; ++j)
    for (int k = 0; k < ad; ++k) {
      const float v = (a[size_t(j) * ad + k] - offset_[size_t(k)]) / scale_[size_t(k)];
      out[size_t(j) * ad + k] = std::clamp(v, -1.0f, 1.0f);
    }
}

GoalRewardFn OffPolicyAgent::goal_reward() const {
  if (env_->goal_dim() == 0) return {};
  const Domain* d = &env_->domain();
  return [d](int n, const float* ag, const float* g, float* r) { d->goal_reward(n, ag, g, r); };
}

void OffPolicyAgent::collect_demonstrations(OffPolicyStats& st) {
  const int n = env_->size(), od = env_->obs_dim(), ad = env_->act_dim(), gd = env_->goal_dim();
  const int T = std::max(1, env_->spec().max_episode_steps);
  demo_ = std::make_unique<ReplayBuffer>(
      ReplayShape{od, ad, gd, n, int64_t(def_.demo_episodes) * T + int64_t(n) * T});
  std::vector<float> obs(size_t(n) * od), act(size_t(n) * ad), scaled(size_t(n) * ad);
  // Each instance's running demonstration episode's states, kept once the episode is.
  std::vector<std::vector<DemoState>> staged(def_.demo_resets > 0 ? size_t(n) : 0);
  // Steps that began under the agent are not demonstrations: the agent's staged steps are kept
  // in its own buffer, and every instance's demonstration starts where the instance stands.
  while (demo_->episodes() < def_.demo_episodes) {
    std::copy(env_->obs(), env_->obs() + size_t(n) * od, obs.begin());
    for (size_t i = 0; i < staged.size(); ++i)
      staged[i].push_back({env_->domain().get_state(int(i)),
                           std::vector<float>(obs.begin() + i * od, obs.begin() + (i + 1) * od),
                           env_->episode_step(int(i))});
    env_->demonstrate(act.data());
    to_scaled(act.data(), n, scaled.data());
    env_->step(act.data());
    for (int i = 0; i < n; ++i) {
      const bool end = env_->terminated()[i] || env_->truncated()[i];
      const float* next = end ? env_->final_obs() + size_t(i) * od : env_->obs() + size_t(i) * od;
      const bool keep = demo_->episodes() < def_.demo_episodes;
      if (keep)
        demo_->add(i, &obs[size_t(i) * od], &scaled[size_t(i) * ad], env_->reward()[i], next,
                   env_->terminated()[i] != 0,
                   gd ? env_->achieved_goal() + size_t(i) * gd : nullptr, end);
      if (!staged.empty() && end) {
        if (keep)
          for (DemoState& d : staged[size_t(i)]) demo_states_.push_back(std::move(d));
        staged[size_t(i)].clear();
      }
      // The agent's buffer never sees a demonstrator step: its running episodes restart here.
      buffer_.discard_staged(i);
    }
    ddpg_->obs_normalizer().update(obs.data(), n, n);
    total_env_steps_ += n;
    demo_steps_ += n;
  }
  for (int i = 0; i < n; ++i) demo_->discard_staged(i);
  env_->take_episodes();  // the demonstrator's episodes are not the agent's
  st.demo_steps = demo_steps_;
}

void OffPolicyAgent::use_demonstrations(const Demonstrations& d, const std::string& path) {
  const int n = env_->size(), od = env_->obs_dim(), ad = env_->act_dim(), gd = env_->goal_dim();
  check_demonstrations_fit(d, path, env_->spec().name, od, ad, gd, true);
  if (def_.demo_episodes < 1)
    throw ConfigError(path + ": demonstrations need 'demo_episodes' > 0 (the trajectories used)");
  if (def_.demo_resets > 0)
    throw ConfigError(
        "config key 'demo_resets' restarts episodes from the demonstrator's "
        "simulator states, which " +
        path + " does not hold");
  if (ext_ || demo_) throw ConfigError("the agent already has its demonstrations");
  if (d.trajectories() < def_.demo_episodes)
    throw ConfigError(path + " holds " + std::to_string(d.trajectories()) +
                      " trajectories, demo_episodes asks for " +
                      std::to_string(def_.demo_episodes));
  int64_t capacity = 0;
  for (int j = 0; j < def_.demo_episodes; ++j) capacity += d.length(j);
  demo_ = std::make_unique<ReplayBuffer>(ReplayShape{od, ad, gd, n, capacity});
  std::vector<float> scaled(static_cast<size_t>(ad));
  for (int j = 0; j < def_.demo_episodes; ++j) {
    const int64_t L = d.length(j);
    for (int64_t t = 0; t < L; ++t) {
      to_scaled(d.act_at(j, t), 1, scaled.data());
      const bool end = t + 1 == L;
      demo_->add(0, d.obs_at(j, t), scaled.data(), d.rew_at(j, t), d.obs_at(j, t + 1),
                 end && d.terminal[size_t(j)], gd ? d.achieved_at(j, t + 1) : nullptr, end);
    }
    // The statistics see the demonstrations' states as the collected ones would (s_t, not s_T).
    ddpg_->obs_normalizer().update(d.obs_at(j, 0), static_cast<int>(L), static_cast<int>(L));
    demo_steps_ += L;
  }
}

bool OffPolicyAgent::maybe_reset_to_demonstration(int i) {
  if (def_.demo_resets <= 0 || demo_states_.empty()) return false;
  if (!(explore_rng_.uniform() < def_.demo_resets)) return false;
  const auto k = size_t(explore_rng_.uniform() * double(demo_states_.size()));
  const DemoState& d = demo_states_[std::min(k, demo_states_.size() - 1)];
  env_->restore(i, d.state, d.obs.data(), d.step);
  return true;
}

OffPolicyStats OffPolicyAgent::iterate(int64_t steps) {
  const auto t0 = std::chrono::steady_clock::now();
  const int n = env_->size(), od = env_->obs_dim(), ad = env_->act_dim(), gd = env_->goal_dim();
  if (steps == 0) steps = n;
  if (steps < 0 || steps % n != 0)
    throw ConfigError("iterate: 'steps' = " + std::to_string(steps) +
                      " must be a positive multiple of the env's " + std::to_string(n) +
                      " instances");
  OffPolicyStats st;
  if (def_.demo_episodes > 0 && !demo_) {
    if (!ext_) {
      collect_demonstrations(st);
    } else if (!ext_->has_demonstrations()) {
      demo_steps_ += ext_->demonstrate(*this, *env_);
    }
  }
  obs_.resize(size_t(n) * od);
  act_.resize(size_t(n) * ad);
  act_env_.resize(size_t(n) * ad);
  const int64_t T = steps / n;
  std::vector<float> collected;
  collected.reserve(size_t(steps) * od);
  double reward_sum = 0;
  for (int64_t t = 0; t < T; ++t) {
    std::copy(env_->obs(), env_->obs() + size_t(n) * od, obs_.begin());
    collected.insert(collected.end(), obs_.begin(), obs_.end());
    if (total_env_steps_ < def_.start_steps) {
      for (float& a : act_) a = float(explore_rng_.uniform(-1.0, 1.0));
    } else {
      ddpg_->act(obs_.data(), n, act_.data());
      for (int i = 0; i < n; ++i) {
        float* a = &act_[size_t(i) * ad];
        // Both draws are taken for every instance, so the stream advances the same way whatever
        // the outcome.
        const bool random = explore_rng_.uniform() < def_.random_eps;
        for (int k = 0; k < ad; ++k) {
          const double e = def_.noise * explore_rng_.normal();
          const double u = explore_rng_.uniform(-1.0, 1.0);
          a[k] = float(std::clamp(random ? u : double(a[k]) + e, -1.0, 1.0));
        }
      }
    }
    to_env(act_.data(), n, act_env_.data());
    env_->step(act_env_.data());
    for (int i = 0; i < n; ++i) {
      const bool end = env_->terminated()[i] || env_->truncated()[i];
      const float* next = end ? env_->final_obs() + size_t(i) * od : env_->obs() + size_t(i) * od;
      const int64_t length = buffer_.staged(i) + 1;
      buffer_.add(i, &obs_[size_t(i) * od], &act_[size_t(i) * ad], env_->reward()[i], next,
                  env_->terminated()[i] != 0, gd ? env_->achieved_goal() + size_t(i) * gd : nullptr,
                  end);
      if (ext_ && end) ext_->episode_stored(buffer_, i, length);
      reward_sum += env_->reward()[i];
      if (end && maybe_reset_to_demonstration(i)) ++st.demo_starts;
    }
    total_env_steps_ += n;
  }
  ddpg_->obs_normalizer().update(collected.data(), int(steps), n);
  std::vector<EpisodeRecord> finished = env_->take_episodes();
  st.collect_seconds = seconds_since(t0);

  const auto t1 = std::chrono::steady_clock::now();
  int64_t updates = 0;
  const bool learning = total_env_steps_ >= def_.start_steps && buffer_.size() > 0;
  if (learning) updates = std::llround(double(steps) * def_.updates_per_step);
  if (ext_) ext_->before_updates(buffer_, steps, learning);
  const int demo_rows = demo_ ? def_.demo_batch : ext_ ? ext_->batch_rows(def_.demo_batch) : 0;
  resize_batch(batch_, def_.batch, od, ad);
  batch_.demo = demo_rows;
  const GoalRewardFn reward = goal_reward();
  DdpgStats sum;
  int64_t actor_steps = 0, last_actor = ddpg_->actor_updates();
  for (int64_t u = 0; u < updates; ++u) {
    sample_transitions(buffer_, 0, def_.batch - demo_rows, def_.relabel_k, reward, sample_rng_,
                       batch_);
    if (demo_rows > 0 && ext_) {
      ext_->sample(def_.batch - demo_rows, demo_rows, sample_rng_, batch_);
    } else if (demo_rows > 0) {
      sample_transitions(*demo_, def_.batch - demo_rows, demo_rows, def_.relabel_k, reward,
                         sample_rng_, batch_);
    }
    if (ext_) ext_->rewrite_rewards(batch_);
    const DdpgStats s = ddpg_->update(batch_, def_.target_sync == TargetSync::every_actor_step);
    sum.critic_loss += s.critic_loss;
    sum.q_mean += s.q_mean;
    sum.target_mean += s.target_mean;
    sum.critic_grad_norm += s.critic_grad_norm;
    if (s.actor_updates != last_actor) {
      last_actor = s.actor_updates;
      ++actor_steps;
      sum.actor_loss += s.actor_loss;
      sum.q_pi_mean += s.q_pi_mean;
      sum.bc_loss += s.bc_loss;
      sum.q_filter_share += s.q_filter_share;
      sum.actor_grad_norm += s.actor_grad_norm;
    }
    sum.actor_updates = s.actor_updates;
    if (!std::isfinite(s.critic_loss) || !std::isfinite(s.actor_loss))
      throw std::runtime_error("off-policy update " + std::to_string(ddpg_->updates()) +
                               ": the loss is not finite (critic " + std::to_string(s.critic_loss) +
                               ", actor " + std::to_string(s.actor_loss) +
                               "); lower the learning rates or check the rewards");
  }
  if (updates > 0 && def_.target_sync == TargetSync::per_iteration) ddpg_->update_targets();
  if (updates > 0) {
    const double U = double(updates), A = double(std::max<int64_t>(actor_steps, 1));
    st.update.critic_loss = sum.critic_loss / U;
    st.update.q_mean = sum.q_mean / U;
    st.update.target_mean = sum.target_mean / U;
    st.update.critic_grad_norm = sum.critic_grad_norm / U;
    st.update.actor_loss = sum.actor_loss / A;
    st.update.q_pi_mean = sum.q_pi_mean / A;
    st.update.bc_loss = sum.bc_loss / A;
    st.update.q_filter_share = sum.q_filter_share / A;
    st.update.actor_grad_norm = sum.actor_grad_norm / A;
  }
  st.update.actor_updates = sum.actor_updates;
  st.update_seconds = seconds_since(t1);

  ++iteration_;
  st.iteration = iteration_;
  st.env_steps = steps;
  st.total_env_steps = total_env_steps_;
  st.demo_steps = demo_steps_;
  st.updates = updates;
  st.total_updates = ddpg_->updates();
  st.buffer_size = buffer_.size();
  st.demo_buffer_size = demo_ ? demo_->size() : 0;
  st.mean_reward = reward_sum / double(steps);
  st.wall_seconds = seconds_since(t0);
  st.samples_per_s = st.wall_seconds > 0 ? double(steps) / st.wall_seconds : 0.0;
  st.update_samples_per_s =
      st.update_seconds > 0 ? double(updates) * def_.batch / st.update_seconds : 0.0;
  st.summarize(std::move(finished), env_->spec().episode_keys);
  if (ext_) ext_->report(st.extension);
  return st;
}

void OffPolicyAgent::act(const float* obs, int n, const float*, bool, float* action, float* logp,
                         float* value) {
  std::vector<float> a(size_t(n) * env_->act_dim());
  ddpg_->act(obs, n, a.data());
  if (value) ddpg_->q_value(obs, a.data(), n, value);
  to_env(a.data(), n, action);
  if (logp) std::fill(logp, logp + n, 0.0f);
}

void OffPolicyAgent::value(const float* obs, int n, float* value) {
  std::vector<float> a(size_t(n) * env_->act_dim());
  ddpg_->act(obs, n, a.data());
  ddpg_->q_value(obs, a.data(), n, value);
}

std::vector<uint8_t> OffPolicyAgent::checkpoint() const {
  ByteWriter w;
  w.put<uint32_t>(kOffMagic);
  w.put<uint32_t>(kOffVersion);
  write_field_record(w, def_);
  ddpg_->save(w);
  buffer_.save(w);
  w.put<uint8_t>(demo_ ? 1 : 0);
  if (demo_) {
    const ReplayShape& s = demo_->shape();
    w.put<int64_t>(s.capacity);
    demo_->save(w);
  }
  w.put<Rng>(explore_rng_);
  w.put<Rng>(sample_rng_);
  w.put<int64_t>(total_env_steps_);
  w.put<int64_t>(iteration_);
  w.put<int64_t>(demo_steps_);
  w.put<uint64_t>(demo_states_.size());
  for (const DemoState& d : demo_states_) {
    w.put_vector(d.state);
    w.put_vector(d.obs);
    w.put<int64_t>(d.step);
  }
  return seal(w.bytes());
}

std::unique_ptr<OffPolicyAgent> OffPolicyAgent::load(const std::vector<uint8_t>& bytes,
                                                     VecEnv& env) {
  const Unsealed u = unseal(bytes.data(), bytes.size(), "off-policy checkpoint");
  ByteReader r(u.data, u.size, "off-policy checkpoint");
  if (r.get<uint32_t>() != kOffMagic)
    throw std::runtime_error("not a taskphase off-policy (DDPG/TD3/HER) checkpoint");
  const uint32_t version = r.get<uint32_t>();
  if (version != kOffVersion && version != 1)
    throw std::runtime_error("off-policy checkpoint version " + std::to_string(version) +
                             " is not supported (expected " + std::to_string(kOffVersion) + ")");
  OffPolicyDef def;
  read_field_record(r, def, "off-policy checkpoint: options");
  auto ddpg = Ddpg::load(r);
  if (ddpg->def().obs_dim != env.obs_dim() || ddpg->def().act_dim != env.act_dim())
    throw std::runtime_error(
        "off-policy checkpoint: made for observations of " + std::to_string(ddpg->def().obs_dim) +
        " and actions of " + std::to_string(ddpg->def().act_dim) + ", this env has " +
        std::to_string(env.obs_dim()) + " and " + std::to_string(env.act_dim()));
  def.ddpg = ddpg->def();
  if (def.buffer_size < 1 || def.batch < 1 || def.demo_batch >= def.batch)
    throw std::runtime_error("off-policy checkpoint: buffer sizes out of range (damaged file?)");
  std::unique_ptr<OffPolicyAgent> a(new OffPolicyAgent(def, env));
  a->ddpg_ = std::move(ddpg);
  a->buffer_.load(r);
  if (r.get<uint8_t>()) {
    const int64_t cap = r.get<int64_t>();
    if (cap < 1 || cap > (int64_t(1) << 31))
      throw std::runtime_error("off-policy checkpoint: demonstration buffer size out of range");
    a->demo_ = std::make_unique<ReplayBuffer>(
        ReplayShape{env.obs_dim(), env.act_dim(), env.goal_dim(), env.size(), cap});
    a->demo_->load(r);
  }
  a->explore_rng_ = r.get<Rng>();
  a->sample_rng_ = r.get<Rng>();
  a->total_env_steps_ = r.get<int64_t>();
  a->iteration_ = r.get<int64_t>();
  a->demo_steps_ = r.get<int64_t>();
  if (version >= 2) {
    const uint64_t count = r.get<uint64_t>();
    if (count > (uint64_t(1) << 31))
      throw std::runtime_error("off-policy checkpoint: demonstration state count out of range");
    a->demo_states_.resize(count);
    for (DemoState& d : a->demo_states_) {
      d.state = r.get_vector<uint8_t>();
      d.obs = r.get_vector<float>();
      d.step = r.get<int64_t>();
      if (d.obs.size() != size_t(env.obs_dim()) || d.step < 0)
        throw std::runtime_error("off-policy checkpoint: a demonstration state does not fit");
    }
  }
  r.expect_done();
  return a;
}

bool looks_like_off_policy_checkpoint(const void* bytes, size_t size) {
  try {
    const Unsealed u = unseal(bytes, size, "off-policy checkpoint");
    if (u.size < 4) return false;
    uint32_t magic;
    std::memcpy(&magic, u.data, 4);
    return magic == kOffMagic;
  } catch (const std::exception&) {
    return false;
  }
}

}  // namespace tp
