// Collecting the demonstrator's transitions through a VecEnv.
#include "learners/expert_buffer.h"

#include <algorithm>
#include <stdexcept>
#include <string>
#include <utility>

#include "core/memory_limit.h"

namespace tp {

int ExpertBuffer::default_demos(int max_episode_steps) {
  if (max_episode_steps < 1) throw std::invalid_argument("episode length must be >= 1");
  const int64_t min_transitions = 50 * 1024;
  return static_cast<int>(
      std::max<int64_t>(50, (min_transitions + max_episode_steps - 1) / max_episode_steps));
}

ExpertBuffer ExpertBuffer::from_rollout(Rollout demonstrations) {
  if (int64_t(demonstrations.T) * demonstrations.N < 1)
    throw std::invalid_argument("expert buffer needs at least 1 transition");
  ExpertBuffer b;
  b.data_ = std::move(demonstrations);
  b.checksum_ = b.sum_values();
  return b;
}

ExpertBuffer ExpertBuffer::from_demonstrations(const Demonstrations& d) {
  if (d.steps() < 1) throw std::invalid_argument("expert buffer needs at least 1 transition");
  if (d.steps() > (int64_t(1) << 30))
    throw std::invalid_argument("expert buffer: " + std::to_string(d.steps()) +
                                " demonstration transitions are too many");
  const int od = d.obs_dim, ad = d.act_dim;
  ExpertBuffer b;
  Rollout& r = b.data_;
  r.resize(static_cast<int>(d.steps()), 1, od, ad);
  for (int j = 0; j < d.trajectories(); ++j) {
    const int64_t L = d.length(j);
    for (int64_t t = 0; t < L; ++t) {
      const size_t k = size_t(d.start[size_t(j)] + t);
      std::copy(d.obs_at(j, t), d.obs_at(j, t) + od, &r.obs[k * od]);
      std::copy(d.act_at(j, t), d.act_at(j, t) + ad, &r.actions[k * ad]);
      r.env_rewards[k] = r.rewards[k] = d.rew_at(j, t);
      r.demo[k] = 1;
      r.logp[k] = 0.0f;
      r.values[k] = 0.0f;
      if (t + 1 < L) continue;
      r.terminated[k] = d.terminal[size_t(j)];
      r.truncated[k] = !d.terminal[size_t(j)];
      r.final_row[k] = static_cast<int32_t>(r.final_obs.size() / od);
      r.final_obs.insert(r.final_obs.end(), d.obs_at(j, L), d.obs_at(j, L) + od);
    }
    EpisodeRecord e;
    e.episode = j;
    e.length = L;
    for (int64_t t = 0; t < L; ++t) e.ret += d.rew_at(j, t);
    e.terminated = d.terminal[size_t(j)] != 0;
    r.episodes.push_back(std::move(e));
  }
  // Every trajectory ended, so nothing reads last_obs; it holds the final observation.
  std::copy(r.final_obs.end() - od, r.final_obs.end(), r.last_obs.begin());
  b.checksum_ = b.sum_values();
  return b;
}

ExpertBuffer ExpertBuffer::collect(VecEnv& env, int64_t transitions) {
  if (transitions < 1) throw std::invalid_argument("expert buffer needs at least 1 transition");
  const int N = env.size(), od = env.obs_dim(), ad = env.act_dim();
  const int64_t steps = (transitions + N - 1) / N;
  if (steps > (int64_t(1) << 30))
    throw std::invalid_argument("expert buffer: " + std::to_string(transitions) +
                                " transitions over " + std::to_string(N) +
                                " instances is too many");
  check_memory(double(steps) * N * (4.0 * (od + ad + 5) + 3.0),
               std::to_string(transitions) + " demonstration transitions");
  ExpertBuffer b;
  Rollout& r = b.data_;
  r.resize(static_cast<int>(steps), N, od, ad);
  env.reset();
  env.take_episodes();
  std::vector<float> act(static_cast<size_t>(N) * ad);
  for (int t = 0; t < r.T; ++t) {
    const size_t row = static_cast<size_t>(t) * N;
    std::copy(env.obs(), env.obs() + static_cast<size_t>(N) * od, &r.obs[row * od]);
    env.demonstrate(act.data());
    std::copy(act.begin(), act.end(), &r.actions[row * ad]);
    env.step(act.data());
    for (int i = 0; i < N; ++i) {
      const size_t k = row + i;
      r.env_rewards[k] = r.rewards[k] = env.reward()[i];
      r.terminated[k] = env.terminated()[i];
      r.truncated[k] = env.truncated()[i];
      r.demo[k] = 1;
      r.logp[k] = 0.0f;  // the demonstrator is deterministic: it has no density to record
      r.values[k] = 0.0f;
      if (r.terminated[k] || r.truncated[k]) {
        r.final_row[k] = static_cast<int32_t>(r.final_obs.size() / od);
        const float* f = env.final_obs() + static_cast<size_t>(i) * od;
        r.final_obs.insert(r.final_obs.end(), f, f + od);
      }
    }
    for (auto& e : env.take_episodes()) r.episodes.push_back(std::move(e));
  }
  std::copy(env.obs(), env.obs() + static_cast<size_t>(N) * od, r.last_obs.begin());
  r.env_steps = steps * N;
  b.checksum_ = b.sum_values();
  return b;
}

double ExpertBuffer::mean_episode_return() const {
  if (data_.episodes.empty()) return 0.0;
  double s = 0.0;
  for (const auto& e : data_.episodes) s += e.ret;
  return s / static_cast<double>(data_.episodes.size());
}

double ExpertBuffer::sum_values() const {
  double s = 0.0;
  for (float v : data_.obs) s += v;
  for (float v : data_.actions) s += v;
  for (float v : data_.final_obs) s += v;
  for (float v : data_.last_obs) s += v;
  for (uint8_t v : data_.terminated) s += v;
  for (uint8_t v : data_.truncated) s += 2.0 * v;
  return s;
}

}  // namespace tp
