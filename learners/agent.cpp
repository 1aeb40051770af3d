// The training agent: collect -> reward hook -> PPO update, its checkpoint and its BC warm start.
#include "learners/agent.h"

#include <algorithm>
#include <chrono>
#include <cstring>
#include <map>
#include <stdexcept>

#include "batch/builtin_policies.h"
#include "core/bytes.h"
#include "core/sealed.h"
#include "learners/demonstrations.h"
#include "parallel/rank_seed.h"

namespace tp {
namespace {

constexpr uint32_t kCheckpointMagic = 0x4F505054;  // Ppo::save's "TPPO"
constexpr const char* kAgentExtra = "agent_state";
constexpr const char* kAgentExtraV1 = "agent";

using Clock = std::chrono::steady_clock;
double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

void check_steps(const char* what, int64_t steps, int n) {
  if (steps % n != 0)
    throw ConfigError(std::string(what) + ": steps = " + std::to_string(steps) +
                      " must be a multiple of the env's " + std::to_string(n) + " instances");
}

}  // namespace

Agent::Agent(const PpoDef& def, VecEnv& env, Communicator* comm)
    : env_(&env), ppo_(std::make_unique<Ppo>(def, env.size(), &env.pool())) {
  ppo_->set_communicator(comm);
  collector_ = std::make_unique<RolloutCollector>(
      env.size(), env.act_dim(), rank_seed(derive_seed(def.seed, 0x434F4C), rank()));
}

uint64_t Agent::mixer_seed() const {
  return rank_seed(derive_seed(ppo_->def().seed, 0x4D4958, mixer_generation_), rank());  // "MIX"
}

void Agent::share_learner() {
  Communicator& comm = ppo_->communicator();
  if (comm.size() == 1) return;
  std::vector<uint8_t> bytes;
  if (comm.rank() == 0) bytes = ppo_->save();
  broadcast_bytes(comm, bytes);
  if (comm.rank() == 0) return;
  auto ppo = Ppo::load(bytes, &env_->pool());
  ppo->set_communicator(&comm);
  ppo_ = std::move(ppo);
}

void Agent::init_from(const std::vector<uint8_t>& checkpoint) {
  ppo_->init_from(*Ppo::load(checkpoint, &env_->pool()));
}

std::unique_ptr<Agent> Agent::load(const std::vector<uint8_t>& bytes, VecEnv& env,
                                   Communicator* comm) {
  std::unique_ptr<Agent> a(new Agent());
  a->env_ = &env;
  std::map<std::string, std::vector<uint8_t>> extras;
  a->ppo_ = Ppo::load(bytes, &env.pool(), &extras);
  a->ppo_->set_communicator(comm);
  const ActorCritic& pi = a->ppo_->policy();
  if (pi.obs_dim() != env.obs_dim() || pi.act_dim() != env.act_dim())
    throw std::runtime_error("checkpoint is for obs " + std::to_string(pi.obs_dim()) + " / act " +
                             std::to_string(pi.act_dim()) + ", the env has " +
                             std::to_string(env.obs_dim()) + " / " + std::to_string(env.act_dim()));
  if (a->ppo_->n_envs() != env.size())
    throw std::runtime_error("checkpoint was trained with " + std::to_string(a->ppo_->n_envs()) +
                             " instances, the env has " + std::to_string(env.size()));
  a->collector_ = std::make_unique<RolloutCollector>(env.size(), env.act_dim(), 0);
  if (extras.count("collector")) a->collector_->load_state(extras["collector"]);
  // "agent_state": steps, mixer generation, whether a mixer exists, its definition (beta there
  // only) and its state. "agent" (before 2026-12-24) also held beta ahead of the generation.
  const bool old_layout = !extras.count(kAgentExtra) && extras.count(kAgentExtraV1);
  if (extras.count(kAgentExtra) || old_layout) {
    ByteReader r(extras[old_layout ? kAgentExtraV1 : kAgentExtra], "agent state");
    a->total_env_steps_ = r.get<int64_t>();
    const double beta = old_layout ? r.get<double>() : 0.0;
    a->mixer_generation_ = r.get<uint64_t>();
    const bool has_mixer = r.get<uint8_t>() != 0;
    a->mixer_def_ = read_control_mixer_def(r);
    if (old_layout) a->mixer_def_.beta = beta;
    if (has_mixer) {
      a->mixer_ =
          std::make_unique<ControlMixer>(env.spec(), env.size(), a->mixer_seed(), a->mixer_def_);
      a->mixer_->load_state(r.get_vector<uint8_t>());
    }
    r.expect_done();
  }
  return a;
}

std::vector<uint8_t> Agent::checkpoint() const {
  std::map<std::string, std::vector<uint8_t>> extras;
  extras["collector"] = collector_->save_state();
  ByteWriter w;
  w.put<int64_t>(total_env_steps_);
  w.put<uint64_t>(mixer_generation_);
  w.put<uint8_t>(mixer_ != nullptr);
  write_control_mixer_def(w, mixer_def_);
  if (mixer_) w.put_vector(mixer_->save_state());
  extras[kAgentExtra] = w.take();
  return ppo_->save(extras);
}

void Agent::save_file(const std::string& path) const {
  const auto bytes = checkpoint();
  const std::string tmp = path + ".tmp";
  FILE* f = std::fopen(tmp.c_str(), "wb");
  if (!f) throw std::runtime_error("cannot write '" + path + "'");
  const bool ok = std::fwrite(bytes.data(), 1, bytes.size(), f) == bytes.size();
  if (std::fclose(f) != 0 || !ok || std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("writing '" + path + "' failed");
}

IterateDef Agent::read_iterate_def(const Config& c, bool has_reward) const {
  IterateDef d;
  // Reward phasing: R = R_f + (1 - reward_beta) R_d; its own continuum, apart from control's beta.
  d.reward_beta = c.number("reward_beta", 1.0, 0.0, 1.0);
  if (has_reward && !c.has("reward_beta"))
    throw ConfigError(
        "agent:iterate: 'reward' needs 'reward_beta' in [0, 1] (the dense reward's "
        "weight is 1 - reward_beta)");
  d.steps = c.integer("steps", int64_t(env_->size()) * 128, 1, int64_t(1) << 31);
  const double beta = c.number("beta", 1.0, 0.0, 1.0);
  d.mixer = read_control_mixer_def(c, mixer_def_);
  d.mixer.beta = beta;
  d.deterministic = c.flag("deterministic", false);
  return d;
}

IterationStats Agent::iterate(const IterateDef& def) {
  VecEnv& env = *env_;
  const int N = env.size();
  const int64_t steps = def.steps > 0 ? def.steps : int64_t(N) * 128;
  check_steps("agent:iterate", steps, N);
  const int T = static_cast<int>(steps / N);
  const ControlMixerDef& md = def.mixer;
  const double beta = md.beta;
  if (beta < 1.0 || mixer_) {
    if (!mixer_ || !same_kind(md, mixer_def_)) {
      ++mixer_generation_;
      mixer_ = std::make_unique<ControlMixer>(env.spec(), N, mixer_seed(), md);
    }
    mixer_->set_beta(beta);
  }
  mixer_def_ = md;

  const auto t0 = Clock::now();
  int64_t rnd_init = 0;
  if (Rnd* rnd = ppo_->rnd(); rnd && !rnd->seeded()) rnd_init = seed_rnd(*rnd);
  collector_->collect(env, ppo_->policy(), beta < 1.0 ? mixer_.get() : nullptr, T, ro_,
                      def.deterministic, ppo_->needs_expert_labels());
  const double collect_s = seconds_since(t0);
  double reward_s = 0;
  if (def.reward) {
    const auto t1 = Clock::now();
    def.reward->process(ro_, ppo_->policy(), def.reward_beta);
    reward_s = seconds_since(t1);
  }
  IterationStats s;
  s.update = ppo_->update(ro_);
  s.update.rnd.rnd_init_steps = rnd_init;
  const double wall = seconds_since(t0);
  total_env_steps_ += ro_.env_steps;

  s.beta = beta;
  double r = 0;
  for (float x : ro_.env_rewards) r += x;
  // Mean per-step target reward of the rollout (the arm schedule's test statistic).
  s.mean_reward = ro_.env_rewards.empty() ? 0.0 : r / ro_.env_rewards.size();
  s.env_steps = ro_.env_steps;
  s.total_env_steps = total_env_steps_;
  s.iteration = ppo_->iteration();
  s.collect_seconds = collect_s;
  s.env_seconds = ro_.env_seconds;
  s.policy_seconds = ro_.policy_seconds;
  s.demo_seconds = ro_.demo_seconds;
  s.reward_seconds = reward_s;
  s.gae_seconds = s.update.prepare_seconds;
  s.update_seconds = s.update.seconds;
  s.wall_seconds = wall;
  s.samples_per_s = wall > 0 ? ro_.env_steps / wall : 0.0;
  s.collect_steps_per_s = collect_s > 0 ? ro_.env_steps / collect_s : 0.0;
  s.update_samples_per_s = s.update.samples_per_s;
  s.summarize(ro_.episodes, env.spec().episode_keys);
  if (def.reward) {
    s.reward.emplace_back("reward_beta", def.reward_beta);
    def.reward->report(s.reward);
  }
  return s;
}

int64_t Agent::seed_rnd(Rnd& rnd) {
  VecEnv& env = *env_;
  const int N = env.size();
  const uint64_t seed = derive_seed(ppo_->def().seed, 0x524E4449);  // "RNDI"
  auto random = make_builtin_policy(BuiltinPolicy::random, env.domain(), N, seed, &env.pool());
  RolloutCollector col(N, env.act_dim(), seed);
  Rollout ro;
  // In rollouts of at most 128 steps (the reference's lumps), each merged as one batch.
  for (int left = rnd.def().init_steps; left > 0;) {
    const int T = std::min(left, 128);
    col.collect(env, *random, nullptr, T, ro);
    rnd.seed_observations(ro.obs.data(), T * N);
    left -= T;
  }
  rnd.mark_seeded();
  return int64_t(rnd.def().init_steps) * N;
}

BcWarmStartDef Agent::read_bc_def(const Config& c) const {
  BcWarmStartDef d;
  d.demo_file = c.text("demo_file", "");
  // A file's transitions need not fill whole rollouts of the env: all of them unless told.
  d.steps = c.integer("steps", d.demo_file.empty() ? int64_t(env_->size()) * 256 : 0,
                      d.demo_file.empty() ? 1 : 0, int64_t(1) << 31);
  d.bc = tp::read_bc_def(c);
  return d;
}

namespace {

// The first `steps` transitions of a file's trajectories (all when 0), one episode id each.
BcData bc_data_from_file(const std::string& path, int64_t steps, const VecEnv& env) {
  const Demonstrations d = read_demonstrations(path);
  check_demonstrations_fit(d, path, env.spec().name, env.obs_dim(), env.act_dim(), 0, false);
  if (steps > d.steps())
    throw ConfigError("agent:bc: steps = " + std::to_string(steps) + " but " + path + " holds " +
                      std::to_string(d.steps()) + " transitions");
  const int64_t n = steps > 0 ? steps : d.steps();
  BcData data;
  data.obs_dim = d.obs_dim;
  data.act_dim = d.act_dim;
  for (int j = 0; j < d.trajectories() && data.size() < n; ++j)
    for (int64_t t = 0; t < d.length(j) && data.size() < n; ++t) {
      data.obs.insert(data.obs.end(), d.obs_at(j, t), d.obs_at(j, t) + d.obs_dim);
      data.act.insert(data.act.end(), d.act_at(j, t), d.act_at(j, t) + d.act_dim);
      data.episode.push_back(j);
    }
  return data;
}

}  // namespace

BcWarmStartStats Agent::behaviour_clone(const BcWarmStartDef& def) {
  if (!def.demo_file.empty()) {
    const BcData data = bc_data_from_file(def.demo_file, def.steps, *env_);
    BcWarmStartStats out;
    out.bc = tp::behaviour_clone(ppo_->policy(), data, def.bc);
    out.demo_episodes = data.episode.empty() ? 0 : data.episode.back() + 1;
    return out;  // no env step was taken
  }
  VecEnv& env = *env_;
  const int N = env.size();
  const int64_t steps = def.steps > 0 ? def.steps : int64_t(N) * 256;
  check_steps("agent:bc", steps, N);
  // Pure scripted demonstrator: beta = 0 and no random injection.
  ControlMixerDef md;
  md.beta = 0.0;
  md.demo_random_prob = 0.0;
  ControlMixer mixer(env.spec(), N, derive_seed(def.bc.seed, 0x4243), md);
  Rollout ro;
  RolloutCollector col(N, env.act_dim(), derive_seed(def.bc.seed, 0x424343));
  const int T = static_cast<int>(steps / N);
  col.collect(env, ppo_->policy(), &mixer, T, ro);
  BcData data;
  data.obs_dim = env.obs_dim();
  data.act_dim = env.act_dim();
  data.obs = ro.obs;
  data.act = ro.actions;
  data.episode.resize(size_t(T) * N);
  // Episode ids for the train/validation split: instance in the high bits, its count below.
  std::vector<int64_t> ep(N, 0);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      const size_t k = size_t(t) * N + i;
      data.episode[k] = int64_t(i) * (int64_t(1) << 32) + ep[i];
      if (ro.terminated[k] || ro.truncated[k]) ++ep[i];
    }
  BcWarmStartStats out;
  out.bc = tp::behaviour_clone(ppo_->policy(), data, def.bc);
  out.demo_episodes = static_cast<int64_t>(ro.episodes.size());
  total_env_steps_ += ro.env_steps;
  return out;
}

std::shared_ptr<BatchPolicy> policy_from_checkpoint(const std::vector<uint8_t>& bytes, int obs_dim,
                                                    int act_dim, ThreadPool* pool) {
  std::shared_ptr<Ppo> ppo(Ppo::load(bytes, pool).release());
  ActorCritic& pi = ppo->policy();
  if (pi.obs_dim() != obs_dim || pi.act_dim() != act_dim)
    throw std::runtime_error("the checkpoint's policy does not fit this env's spaces");
  return std::shared_ptr<BatchPolicy>(ppo, &pi);
}

std::vector<uint8_t> read_checkpoint_file(const std::string& path) {
  return Ppo::read_file(path);
}

bool looks_like_checkpoint(const void* bytes, size_t size) {
  uint32_t magic = 0;
  if (is_sealed(bytes, size)) return true;
  if (size < 8) return false;
  std::memcpy(&magic, bytes, 4);
  return magic == kCheckpointMagic;
}

}  // namespace tp
