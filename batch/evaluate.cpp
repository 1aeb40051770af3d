// Evaluation of a policy on the first episodes of a fresh, seeded batch.
#include "batch/evaluate.h"

#include <algorithm>

namespace tp {

EvaluateDef read_evaluate_def(const Config& c, int default_threads) {
  EvaluateDef d;
  d.episodes = static_cast<int>(c.integer("episodes", d.episodes, 1, 1000000));
  d.seed = static_cast<uint64_t>(c.integer("seed", 1, 0, int64_t(1) << 53));
  d.threads = static_cast<int>(c.integer("threads", default_threads, 1, 256));
  d.deterministic = c.flag("deterministic", d.deterministic);
  return d;
}

void clamp_actions(const BoxSpace& box, int n, float* actions) {
  const int ad = box.dim();
  for (int i = 0; i < n; ++i)
    for (int k = 0; k < ad; ++k) {
      float& a = actions[size_t(i) * ad + k];
      a = std::clamp(a, box.low[k], box.high[k]);
    }
}

std::vector<EpisodeRecord> play_first_episodes(VecEnv& env, BatchPolicy& policy, uint64_t seed,
                                               bool deterministic) {
  const int n = env.size(), ad = env.act_dim();
  std::vector<float> act(static_cast<size_t>(n) * ad), noise(act.size(), 0.0f), logp(n), value(n);
  std::vector<Rng> rng(n);
  for (int i = 0; i < n; ++i) rng[i] = Rng::stream(seed, static_cast<uint64_t>(i), 0x4556);
  const bool draw_noise = !deterministic && policy.uses_noise();
  std::vector<EpisodeRecord> first(n);
  std::vector<uint8_t> done(n, 0);
  int remaining = n;
  while (remaining > 0) {
    if (draw_noise)
      for (int i = 0; i < n; ++i)
        for (int k = 0; k < ad; ++k)
          noise[size_t(i) * ad + k] = static_cast<float>(rng[i].normal());
    policy.act(env.obs(), n, noise.data(), deterministic, act.data(), logp.data(), value.data());
    clamp_actions(env.spec().action, n, act.data());
    env.step(act.data());
    for (auto& r : env.take_episodes()) {
      if (r.episode == 0 && !done[r.instance]) {
        done[r.instance] = 1;
        first[r.instance] = std::move(r);
        --remaining;
      }
    }
  }
  return first;
}

Evaluation evaluate(const DomainMaker& domain, const EvaluateDef& def, BuiltinPolicy policy) {
  return evaluate(domain, def, [&](VecEnv& env) -> std::shared_ptr<BatchPolicy> {
    return make_builtin_policy(policy, env.domain(), env.size(), def.seed, &env.pool());
  });
}

Evaluation evaluate(const DomainMaker& domain, const EvaluateDef& def,
                    const PolicyMaker& make_policy) {
  auto env = std::make_unique<VecEnv>(domain(def.episodes), def.seed, def.threads);
  std::shared_ptr<BatchPolicy> policy = make_policy(*env);
  if (!policy) throw ConfigError("evaluate: no policy to evaluate");
  if (policy->obs_dim() != env->obs_dim() || policy->act_dim() != env->act_dim())
    throw std::runtime_error("the policy does not fit this env's spaces");
  return {env->spec().episode_keys,
          play_first_episodes(*env, *policy, def.seed, def.deterministic)};
}

}  // namespace tp
