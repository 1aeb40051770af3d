// Rollout storage and the collector that mixes agent and demonstrator control.
#include "batch/rollout.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "core/bytes.h"
#include "core/memory_limit.h"

namespace tp {
namespace {

// Instances per thread below which the exploration noise is drawn on the calling thread.
constexpr int kNoiseGrain = 1024;

}  // namespace

void Rollout::resize(int T_, int N_, int obs_dim_, int act_dim_) {
  T = T_;
  N = N_;
  obs_dim = obs_dim_;
  act_dim = act_dim_;
  const size_t steps = static_cast<size_t>(T) * N;
  // Per step: observation and action floats, five more floats or ints, three flags.
  check_memory(double(steps) * (4.0 * (obs_dim + act_dim + 5) + 3.0), "rollout buffer");
  obs.resize(steps * obs_dim);
  actions.resize(steps * act_dim);
  logp.resize(steps);
  values.resize(steps);
  env_rewards.resize(steps);
  rewards.resize(steps);
  terminated.resize(steps);
  truncated.resize(steps);
  demo.resize(steps);
  final_values.assign(steps, 0.0f);
  final_row.assign(steps, -1);
  final_obs.clear();
  last_obs.resize(static_cast<size_t>(N) * obs_dim);
  last_values.resize(N);
  episodes.clear();
  env_steps = 0;
  env_seconds = policy_seconds = demo_seconds = 0;
}

const float* Rollout::next_obs(int t, int i) const {
  const size_t k = static_cast<size_t>(t) * N + i;
  if (final_row[k] >= 0) return &final_obs[static_cast<size_t>(final_row[k]) * obs_dim];
  if (t + 1 < T) return &obs[(k + N) * obs_dim];
  return &last_obs[static_cast<size_t>(i) * obs_dim];
}

double Rollout::demo_share() const {
  if (demo.empty()) return 0.0;
  size_t c = 0;
  for (uint8_t d : demo) c += d != 0;
  return static_cast<double>(c) / static_cast<double>(demo.size());
}

RolloutCollector::RolloutCollector(int n, int act_dim, uint64_t seed)
    : n_(n),
      act_dim_(act_dim),
      noise_rng_(n),
      noise_(static_cast<size_t>(n) * act_dim),
      agent_act_(static_cast<size_t>(n) * act_dim),
      agent_logp_(n),
      clipped_(static_cast<size_t>(n) * act_dim),
      demo_act_(static_cast<size_t>(n) * act_dim),
      demo_logp_(n),
      mask_(n, 1),
      injected_(n, 0) {
  for (int i = 0; i < n; ++i) noise_rng_[i] = Rng::stream(seed, static_cast<uint64_t>(i), 0x4E4F);
}

void RolloutCollector::collect(VecEnv& env, BatchPolicy& policy, ControlMixer* mixer, int T,
                               Rollout& out, bool deterministic, bool label_expert) {
  const int N = env.size(), od = env.obs_dim(), ad = env.act_dim();
  if (N != n_ || ad != act_dim_) {
    throw std::invalid_argument("rollout collector was made for " + std::to_string(n_) +
                                " instances of action size " + std::to_string(act_dim_) +
                                ", the env has " + std::to_string(N) + " of size " +
                                std::to_string(ad));
  }
  if (policy.obs_dim() != od || policy.act_dim() != ad) {
    throw std::invalid_argument("policy expects obs " + std::to_string(policy.obs_dim()) +
                                " / act " + std::to_string(policy.act_dim()) + ", env gives " +
                                std::to_string(od) + " / " + std::to_string(ad));
  }
  if (T < 1) throw std::invalid_argument("rollout length must be at least 1 step");
  out.resize(T, N, od, ad);
  if (label_expert) {
    out.expert_actions.resize(static_cast<size_t>(T) * N * ad);
  } else {
    out.expert_actions.clear();
  }
  const auto& lo = env.spec().action.low;
  const auto& hi = env.spec().action.high;
  const bool mixing = mixer != nullptr && !mixer->always_agent();
  std::vector<int64_t> step_in_episode(N);
  std::vector<std::pair<size_t, int32_t>> truncated_rows;  // (t*N+i, final row)
  using Clock = std::chrono::steady_clock;
  auto lap = [](Clock::time_point& since) {
    const auto now = Clock::now();
    const double s = std::chrono::duration<double>(now - since).count();
    since = now;
    return s;
  };
  auto tick = Clock::now();

  for (int t = 0; t < T; ++t) {
    const size_t base = static_cast<size_t>(t) * N;
    std::memcpy(&out.obs[base * od], env.obs(), sizeof(float) * N * od);
    if (!deterministic) {
      // A normal draw costs tens of nanoseconds: only large batches are worth a worker.
      env.pool().parallel_for(
          N, 1,
          [&](int, int b, int e) {
            for (int i = b; i < e; ++i)
              for (int k = 0; k < ad; ++k)
                noise_[static_cast<size_t>(i) * ad + k] =
                    static_cast<float>(noise_rng_[i].normal());
          },
          kNoiseGrain);
    }
    lap(tick);
    policy.act(env.obs(), N, noise_.data(), deterministic, agent_act_.data(), agent_logp_.data(),
               &out.values[base]);
    out.policy_seconds += lap(tick);
    float* executed = &out.actions[base * ad];
    float* logp = &out.logp[base];
    if (mixing) {
      for (int i = 0; i < N; ++i) step_in_episode[i] = env.episode_step(i);
      mixer->choose(step_in_episode.data(), mask_.data());
      env.demonstrate(demo_act_.data());
      if (label_expert)
        std::memcpy(&out.expert_actions[base * ad], demo_act_.data(), sizeof(float) * N * ad);
      mixer->behave(mask_.data(), demo_act_.data(), demo_logp_.data(), injected_.data());
      out.demo_seconds += lap(tick);
      for (int i = 0; i < N; ++i) {
        const float* src = mask_[i] ? &agent_act_[size_t(i) * ad] : &demo_act_[size_t(i) * ad];
        std::memcpy(executed + size_t(i) * ad, src, sizeof(float) * ad);
        logp[i] = mask_[i] ? agent_logp_[i] : demo_logp_[i];
        out.demo[base + i] = mask_[i] ? 0 : (injected_[i] ? 2 : 1);
      }
    } else {
      if (label_expert) {
        env.demonstrate(&out.expert_actions[base * ad]);
        out.demo_seconds += lap(tick);
      }
      std::memcpy(executed, agent_act_.data(), sizeof(float) * N * ad);
      std::memcpy(logp, agent_logp_.data(), sizeof(float) * N);
      std::fill(&out.demo[base], &out.demo[base] + N, 0);
    }
    // Only what reaches the environment is clipped; the stored action stays the raw sample.
    for (int i = 0; i < N; ++i)
      for (int k = 0; k < ad; ++k) {
        const size_t j = size_t(i) * ad + k;
        clipped_[j] = std::clamp(executed[j], lo[k], hi[k]);
      }
    lap(tick);
    env.step(clipped_.data());
    out.env_seconds += lap(tick);
    std::memcpy(&out.env_rewards[base], env.reward(), sizeof(float) * N);
    std::memcpy(&out.terminated[base], env.terminated(), N);
    std::memcpy(&out.truncated[base], env.truncated(), N);
    for (int i = 0; i < N; ++i) {
      if (!(out.terminated[base + i] | out.truncated[base + i])) continue;
      const int32_t row = static_cast<int32_t>(out.final_obs.size() / od);
      const float* f = env.final_obs() + size_t(i) * od;
      out.final_obs.insert(out.final_obs.end(), f, f + od);
      out.final_row[base + i] = row;
      if (out.truncated[base + i] && !out.terminated[base + i])
        truncated_rows.emplace_back(base + i, row);
    }
    for (auto& ep : env.take_episodes()) out.episodes.push_back(std::move(ep));
  }
  out.rewards = out.env_rewards;
  std::memcpy(out.last_obs.data(), env.obs(), sizeof(float) * N * od);
  lap(tick);
  policy.value(out.last_obs.data(), N, out.last_values.data());
  if (!truncated_rows.empty()) {
    // One batched critic call for every truncation in the rollout.
    std::vector<float> obs(truncated_rows.size() * od), v(truncated_rows.size());
    for (size_t k = 0; k < truncated_rows.size(); ++k)
      std::memcpy(&obs[k * od], &out.final_obs[size_t(truncated_rows[k].second) * od],
                  sizeof(float) * od);
    policy.value(obs.data(), static_cast<int>(truncated_rows.size()), v.data());
    for (size_t k = 0; k < truncated_rows.size(); ++k)
      out.final_values[truncated_rows[k].first] = v[k];
  }
  out.policy_seconds += lap(tick);
  out.env_steps = static_cast<int64_t>(T) * N;
}

std::vector<uint8_t> RolloutCollector::save_state() const {
  ByteWriter w;
  w.put<uint32_t>(0x524F4C31);  // "ROL1"
  w.put_vector(noise_rng_);
  return w.take();
}

void RolloutCollector::load_state(const std::vector<uint8_t>& bytes) {
  ByteReader r(bytes, "rollout collector state");
  if (r.get<uint32_t>() != 0x524F4C31) throw std::runtime_error("rollout collector state: bad tag");
  auto v = r.get_vector<Rng>();
  r.expect_done();
  if (static_cast<int>(v.size()) != n_) {
    throw std::runtime_error("rollout collector state is for " + std::to_string(v.size()) +
                             " instances, this collector has " + std::to_string(n_));
  }
  noise_rng_ = std::move(v);
}

}  // namespace tp
