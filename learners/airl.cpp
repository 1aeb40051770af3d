// AIRL discriminator training on rollouts against demonstrations, and the dense reward it gives.
#include "learners/airl.h"

#include <algorithm>
#include <numeric>
#include <stdexcept>

#include "core/bytes.h"

namespace tp {
namespace {

constexpr const char* kMagic = "taskphase-airl-1";

void write_def(ByteWriter& w, const AirlDef& d) {
  w.put<int32_t>(d.obs_dim);
  w.put<int32_t>(d.act_dim);
  w.put<int32_t>(d.n_envs);
  w.put_vector(d.hidden);
  w.put<double>(d.lr);
  w.put<double>(d.adam_eps);
  w.put<double>(d.gamma);
  w.put<int32_t>(d.batch);
  w.put<int32_t>(d.steps_per_update);
  w.put<int32_t>(static_cast<int32_t>(d.dense_form));
  w.put<double>(d.dense_scale);
  w.put_string(d.mixer);
  w.put<uint8_t>(d.normalize_obs);
  w.put<double>(d.obs_clip);
  w.put<uint64_t>(d.seed);
}

AirlDef read_def(ByteReader& r) {
  AirlDef d;
  d.obs_dim = r.get<int32_t>();
  d.act_dim = r.get<int32_t>();
  d.n_envs = r.get<int32_t>();
  d.hidden = r.get_vector<int>();
  d.lr = r.get<double>();
  d.adam_eps = r.get<double>();
  d.gamma = r.get<double>();
  d.batch = r.get<int32_t>();
  d.steps_per_update = r.get<int32_t>();
  const int32_t form = r.get<int32_t>();
  if (form != 0 && form != 1) throw std::runtime_error("AIRL state: unknown dense form");
  d.dense_form = static_cast<DenseForm>(form);
  d.dense_scale = r.get<double>();
  d.mixer = r.get_string();
  d.normalize_obs = r.get<uint8_t>() != 0;
  d.obs_clip = r.get<double>();
  d.seed = r.get<uint64_t>();
  return d;
}

void check_magic(ByteReader& r) {
  if (r.get_string() != kMagic) throw std::runtime_error("not an AIRL state (wrong header)");
}

// The first M entries of a uniformly random permutation of [0, n) (partial Fisher-Yates on a
// fresh identity, so the only state carried between calls is the RNG's).
void draw_without_replacement(Rng& rng, int64_t n, int M, std::vector<int64_t>& perm,
                              std::vector<int64_t>& out) {
  perm.resize(static_cast<size_t>(n));
  std::iota(perm.begin(), perm.end(), int64_t(0));
  out.resize(M);
  for (int j = 0; j < M; ++j) {
    const int64_t r = rng.uniform_int(j, n - 1);
    std::swap(perm[j], perm[r]);
    out[j] = perm[j];
  }
}

}  // namespace

DenseForm dense_form_from_name(const std::string& name) {
  if (name == "softplus") return DenseForm::softplus;
  if (name == "logit") return DenseForm::logit;
  throw ConfigError("config key 'dense_form' = '" + name +
                    "' is not allowed; choose one of softplus | logit");
}

const char* dense_form_name(DenseForm f) {
  return f == DenseForm::softplus ? "softplus" : "logit";
}

AirlDef read_airl_def(const Config& c, int obs_dim, int act_dim, int n_envs) {
  AirlDef d;
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  d.n_envs = n_envs;
  d.hidden.clear();
  for (double h : c.numbers("hidden", {128, 128}, 1, 4096)) {
    if (h != std::floor(h)) throw ConfigError("config key 'hidden' must list whole layer widths");
    d.hidden.push_back(static_cast<int>(h));
  }
  if (d.hidden.empty()) throw ConfigError("config key 'hidden' must list at least one layer");
  d.lr = c.number("lr", d.lr, 0.0, 1.0);
  d.adam_eps = c.number("adam_eps", d.adam_eps, 0.0, 1.0);
  d.gamma = c.number("gamma", d.gamma, 0.0, 1.0);
  d.batch = static_cast<int>(c.integer("batch", d.batch, 1, 1 << 22));
  d.steps_per_update = static_cast<int>(c.integer("steps_per_update", d.steps_per_update, 0, 1000));
  d.dense_form = dense_form_from_name(c.choice("dense_form", "softplus", {"softplus", "logit"}));
  d.dense_scale = c.number("dense_scale", d.dense_scale, 0.0, 1e6);
  d.mixer = c.choice("mixer", d.mixer, {"constant", "random"});
  d.normalize_obs = c.flag("normalize_obs", d.normalize_obs);
  d.obs_clip = c.number("obs_clip", d.obs_clip, 0.1, 1e6);
  d.seed = static_cast<uint64_t>(c.integer("seed", 0, 0, int64_t(1) << 53));
  return d;
}

void Airl::report(std::vector<std::pair<std::string, double>>& out) const {
  out.emplace_back("disc_loss", stats_.disc_loss);
  out.emplace_back("disc_acc_expert", stats_.disc_acc_expert);
  out.emplace_back("disc_acc_policy", stats_.disc_acc_policy);
  out.emplace_back("dense_reward_mean", stats_.dense_reward_mean);
}

Airl::Airl(const AirlDef& def, std::shared_ptr<const ExpertBuffer> expert, int threads)
    : def_(def),
      expert_(std::move(expert)),
      disc_(def.obs_dim, def.hidden, def.gamma),
      lane1_(def.obs_dim, def.hidden, def.gamma),
      pool_(threads >= 2 ? std::make_unique<ThreadPool>(2) : nullptr),
      norm_(def.obs_dim, def.normalize_obs, def.obs_clip),
      rng_(Rng::stream(def.seed, 0x4149524C, 0x53414D50)),
      mixer_(def.n_envs, derive_seed(def.seed, 0x4149524C, 0x4D4958), def.mixer) {
  if (!expert_ || expert_->size() < 1) throw std::invalid_argument("AIRL needs demonstrations");
  if (expert_->obs_dim() != def.obs_dim || expert_->act_dim() != def.act_dim) {
    throw std::invalid_argument("AIRL: demonstrations have obs/act size " +
                                std::to_string(expert_->obs_dim()) + "/" +
                                std::to_string(expert_->act_dim()) + ", the discriminator " +
                                std::to_string(def.obs_dim) + "/" + std::to_string(def.act_dim));
  }
  if (def.n_envs < 1 || def.batch < 1 || def.steps_per_update < 0)
    throw std::invalid_argument("AIRL: n_envs and batch must be >= 1, steps_per_update >= 0");
  disc_.init(def.seed);
  adam_ = Adam<float>(disc_.params().size());
  // The demonstrations fix the input statistics; the first rollout is merged in before the first
  // step (so features constant in the demonstrations do not blow up) and they are frozen after.
  const Rollout& e = expert_->data();
  norm_.update(e.obs.data(), static_cast<int>(expert_->size()), static_cast<int>(expert_->size()));
}

void Airl::gather_policy(const Rollout& ro, const int64_t* idx, int M) {
  const size_t od = size_t(def_.obs_dim);
  for (int j = 0; j < M; ++j) {
    const int64_t k = idx ? idx[j] : j;
    const int t = static_cast<int>(k / ro.N), i = static_cast<int>(k % ro.N);
    std::copy_n(&ro.obs[size_t(k) * od], od, &s_[j * od]);
    std::copy_n(ro.next_obs(t, i), od, &s2_[j * od]);
    done_[j] = ro.terminated[size_t(k)];
    logp_[j] = ro.logp[size_t(k)];
    label_[j] = 0;
  }
}

void Airl::gather_expert(const ExpertBuffer& e, const int64_t* idx, int M, BatchPolicy& policy) {
  const size_t od = size_t(def_.obs_dim), ad = size_t(def_.act_dim);
  const size_t base = s_.size() / od - M;  // expert rows go last
  for (int j = 0; j < M; ++j) {
    const int64_t k = idx[j];
    std::copy_n(e.obs(k), od, &s_[(base + j) * od]);
    std::copy_n(e.next_obs(k), od, &s2_[(base + j) * od]);
    std::copy_n(e.action(k), ad, &act_[j * ad]);
    done_[base + j] = e.terminated(k) ? 1 : 0;
    label_[base + j] = 1;
  }
  // log pi_current(a_E | s_E) on raw observations, without gradient.
  policy.log_prob(&s_[base * od], act_.data(), M, &logp_[base]);
}

template <class F>
void Airl::run_lanes(const F& fn) {
  if (pool_) {
    pool_->parallel_for(2, 1, [&](int, int b, int e) {
      for (int l = b; l < e; ++l) fn(l);
    });
  } else {
    fn(0);
    fn(1);
  }
}

void Airl::evaluate_gathered(int M) {
  norm_.normalize(s_.data(), M, s_.data());
  norm_.normalize(s2_.data(), M, s2_.data());
  std::copy(disc_.params().begin(), disc_.params().end(), lane1_.params().begin());
  split_ = (M + 1) / 2;
  f_.resize(M);
  logit_.resize(M);
  const size_t od = size_t(def_.obs_dim);
  run_lanes([&](int lane) {
    const int b = lane == 0 ? 0 : split_, n = lane == 0 ? split_ : M - split_;
    if (n <= 0) return;
    AirlDiscriminator<float>& d = lane == 0 ? disc_ : lane1_;
    d.forward(&s_[b * od], &s2_[b * od], &done_[b], &logp_[b], n);
    std::copy(d.f(), d.f() + n, f_.begin() + b);
    std::copy(d.logit(), d.logit() + n, logit_.begin() + b);
  });
}

AirlAccuracy Airl::train_step(const Rollout& ro, BatchPolicy& policy) {
  if (policy.obs_dim() != def_.obs_dim || policy.act_dim() != def_.act_dim)
    throw std::invalid_argument("AIRL: the policy's obs/act sizes differ from the discriminator's");
  const int64_t total = int64_t(ro.T) * ro.N;
  if (total < 1) throw std::invalid_argument("AIRL: empty rollout");
  const int M = static_cast<int>(std::min<int64_t>({def_.batch, total, expert_->size()}));
  const size_t od = size_t(def_.obs_dim);
  s_.resize(2 * od * M);
  s2_.resize(2 * od * M);
  act_.resize(size_t(def_.act_dim) * M);
  logp_.resize(2 * size_t(M));
  done_.resize(2 * size_t(M));
  label_.resize(2 * size_t(M));

  std::vector<int64_t> pol_idx;
  if (M < total) draw_without_replacement(rng_, total, M, perm_, pol_idx);
  gather_policy(ro, M < total ? pol_idx.data() : nullptr, M);
  draw_without_replacement(rng_, expert_->size(), M, perm_, idx_);
  gather_expert(*expert_, idx_.data(), M, policy);
  evaluate_gathered(2 * M);

  AirlAccuracy acc;
  const float* lg = logit_.data();
  double se = 0, sp = 0;
  for (int j = 0; j < M; ++j) {
    acc.policy += lg[j] < 0 ? 1 : 0;
    acc.expert += lg[M + j] > 0 ? 1 : 0;
    sp += lg[j];
    se += lg[M + j];
  }
  acc.policy /= M;
  acc.expert /= M;
  stats_.logit_policy += sp / M;
  stats_.logit_expert += se / M;
  // Rows [0, M) are the policy's and [M, 2M) the expert's; the lanes split at M, so each lane
  // weighs its samples by the whole batch's 1 / M.
  double lane_loss[2] = {0, 0};
  run_lanes([&](int lane) {
    const int b = lane == 0 ? 0 : split_, n = lane == 0 ? split_ : 2 * M - split_;
    AirlDiscriminator<float>& d = lane == 0 ? disc_ : lane1_;
    lane_loss[lane] = d.loss_and_grad(&done_[b], &label_[b], n, 1.0 / M, 1.0 / M);
  });
  acc.loss = lane_loss[0] + lane_loss[1];
  float* g = disc_.grads().data();
  const float* g1 = lane1_.grads().data();
  for (size_t k = 0; k < disc_.grads().size(); ++k) g[k] += g1[k];
  adam_.step(disc_.params().data(), disc_.grads().data(), 1.0,
             AdamDef{def_.lr, 0.9, 0.999, def_.adam_eps});
  ++updates_;
  return acc;
}

void Airl::process(Rollout& ro, BatchPolicy& policy, double beta) {
  if (ro.obs_dim != def_.obs_dim || ro.act_dim != def_.act_dim)
    throw std::invalid_argument(
        "AIRL: the rollout's obs/act sizes differ from the discriminator's");
  if (ro.N != def_.n_envs)
    throw std::invalid_argument("AIRL was made for " + std::to_string(def_.n_envs) +
                                " instances per rollout, got " + std::to_string(ro.N));
  if (!(beta >= 0.0 && beta <= 1.0))
    throw ConfigError("config key 'beta' = " + std::to_string(beta) +
                      " is out of range; allowed [0, 1]");
  const size_t total = size_t(ro.T) * ro.N;
  stats_ = AirlStats{};
  stats_.dense_weight = 1.0 - beta;
  dense_.assign(total, 0.0f);
  if (1.0 - beta > 0.0) {
    if (updates_ == 0 && !norm_fitted_) {
      norm_.update(ro.obs.data(), static_cast<int>(total), static_cast<int>(total));
      norm_fitted_ = true;
    }
    for (int k = 0; k < def_.steps_per_update; ++k) {
      const AirlAccuracy a = train_step(ro, policy);
      stats_.disc_loss += a.loss;
      stats_.disc_acc_expert += a.expert;
      stats_.disc_acc_policy += a.policy;
      ++stats_.disc_steps;
    }
    if (stats_.disc_steps > 0) {
      const double n = stats_.disc_steps;
      stats_.disc_loss /= n;
      stats_.disc_acc_expert /= n;
      stats_.disc_acc_policy /= n;
      stats_.logit_expert /= n;
      stats_.logit_policy /= n;
    }
    // R_d of every step with the updated discriminator and the stored log-probs.
    const int chunk = std::max(1, std::min<int>(def_.batch, 8192));
    const size_t od = size_t(def_.obs_dim);
    s_.resize(od * chunk);
    s2_.resize(od * chunk);
    logp_.resize(chunk);
    done_.resize(chunk);
    label_.resize(chunk);
    std::vector<int64_t> idx(chunk);
    double sum = 0.0;
    for (size_t b = 0; b < total; b += chunk) {
      const int M = static_cast<int>(std::min<size_t>(chunk, total - b));
      for (int j = 0; j < M; ++j) idx[j] = int64_t(b) + j;
      gather_policy(ro, idx.data(), M);
      evaluate_gathered(M);
      const float* lg = logit_.data();
      for (int j = 0; j < M; ++j) {
        dense_[b + j] = static_cast<float>(dense_reward(def_.dense_form, lg[j], def_.dense_scale));
        sum += dense_[b + j];
      }
    }
    stats_.dense_reward_mean = total ? sum / double(total) : 0.0;
  }
  mixer_.mix(ro.T, beta, dense_.data(), ro.env_rewards.data(), ro.rewards.data());
  double mixed = 0.0;
  for (size_t k = 0; k < total; ++k) mixed += ro.rewards[k];
  stats_.mixed_reward_mean = total ? mixed / double(total) : 0.0;
  stats_.updates = updates_;
}

void Airl::reward(const float* obs, const float* next_obs, const uint8_t* done, const float* logp,
                  int n, float* r_d, float* f_out) {
  const size_t od = size_t(def_.obs_dim);
  const int chunk = std::max(1, std::min(def_.batch, 8192));
  for (int b = 0; b < n; b += chunk) {
    const int M = std::min(chunk, n - b);
    s_.assign(obs + size_t(b) * od, obs + size_t(b + M) * od);
    s2_.assign(next_obs + size_t(b) * od, next_obs + size_t(b + M) * od);
    done_.assign(done + b, done + b + M);
    logp_.assign(logp + b, logp + b + M);
    evaluate_gathered(M);
    for (int j = 0; j < M; ++j) {
      r_d[b + j] = static_cast<float>(dense_reward(def_.dense_form, logit_[j], def_.dense_scale));
      if (f_out) f_out[b + j] = f_[j];
    }
  }
}

AirlAccuracy Airl::accuracy(const Rollout& ro, const ExpertBuffer& expert, BatchPolicy& policy,
                            int64_t max_expert) {
  if (expert.obs_dim() != def_.obs_dim || expert.act_dim() != def_.act_dim)
    throw std::invalid_argument("AIRL: demonstrations of the wrong obs/act size");
  AirlAccuracy acc;
  const size_t od = size_t(def_.obs_dim);
  const int chunk = std::max(1, std::min(def_.batch, 8192));
  // Policy side: every transition of the rollout.
  const int64_t total = int64_t(ro.T) * ro.N;
  double loss_p = 0.0, hit_p = 0.0;
  std::vector<int64_t> idx(chunk);
  for (int64_t b = 0; b < total; b += chunk) {
    const int M = static_cast<int>(std::min<int64_t>(chunk, total - b));
    s_.resize(od * M);
    s2_.resize(od * M);
    logp_.resize(M);
    done_.resize(M);
    label_.resize(M);
    for (int j = 0; j < M; ++j) idx[j] = b + j;
    gather_policy(ro, idx.data(), M);
    evaluate_gathered(M);
    for (int j = 0; j < M; ++j) {
      hit_p += logit_[j] < 0 ? 1 : 0;
      loss_p += softplus(logit_[j]);
    }
  }
  // Expert side: an evenly spaced subset, so the answer needs no random draw.
  const int64_t E = std::min(expert.size(), std::max<int64_t>(max_expert, 1));
  double loss_e = 0.0, hit_e = 0.0;
  for (int64_t b = 0; b < E; b += chunk) {
    const int M = static_cast<int>(std::min<int64_t>(chunk, E - b));
    s_.resize(od * M);
    s2_.resize(od * M);
    act_.resize(size_t(def_.act_dim) * M);
    logp_.resize(M);
    done_.resize(M);
    label_.resize(M);
    for (int j = 0; j < M; ++j) idx[j] = (b + j) * expert.size() / E;
    gather_expert(expert, idx.data(), M, policy);
    evaluate_gathered(M);
    for (int j = 0; j < M; ++j) {
      hit_e += logit_[j] > 0 ? 1 : 0;
      loss_e += softplus(-double(logit_[j]));
    }
  }
  acc.policy = total ? hit_p / double(total) : 0.0;
  acc.expert = hit_e / double(E);
  acc.loss = (total ? loss_p / double(total) : 0.0) + loss_e / double(E);
  return acc;
}

std::vector<uint8_t> Airl::save() const {
  ByteWriter w;
  w.put_string(kMagic);
  write_def(w, def_);
  w.put<int64_t>(expert_->size());
  w.put<double>(expert_->checksum());
  w.put_vector(std::vector<float>(disc_.params().begin(), disc_.params().end()));
  w.put_vector(adam_.m());
  w.put_vector(adam_.v());
  w.put<int64_t>(adam_.steps());
  norm_.save(w);
  w.put<uint8_t>(norm_fitted_);
  w.put<Rng>(rng_);
  w.put_vector(mixer_.save_state());
  w.put<int64_t>(updates_);
  return w.take();
}

AirlDef Airl::peek_def(const std::vector<uint8_t>& bytes, int64_t* expert_size) {
  ByteReader r(bytes, "AIRL state");
  check_magic(r);
  AirlDef d = read_def(r);
  const int64_t n = r.get<int64_t>();
  if (expert_size) *expert_size = n;
  return d;
}

std::unique_ptr<Airl> Airl::load(const std::vector<uint8_t>& bytes,
                                 std::shared_ptr<const ExpertBuffer> expert, int threads) {
  ByteReader r(bytes, "AIRL state");
  check_magic(r);
  const AirlDef def = read_def(r);
  auto a = std::make_unique<Airl>(def, std::move(expert), threads);
  const int64_t size = r.get<int64_t>();
  const double sum = r.get<double>();
  if (size != a->expert_->size() || sum != a->expert_->checksum())
    throw std::runtime_error(
        "AIRL state: the demonstrations differ from the ones it was trained with (size " +
        std::to_string(a->expert_->size()) + " vs " + std::to_string(size) + ")");
  auto params = r.get_vector<float>();
  auto m = r.get_vector<float>();
  auto v = r.get_vector<float>();
  const size_t P = a->disc_.params().size();
  if (params.size() != P || m.size() != P || v.size() != P)
    throw std::runtime_error("AIRL state: parameter count does not match its options");
  a->disc_.params().assign(params.begin(), params.end());
  a->adam_.m() = std::move(m);
  a->adam_.v() = std::move(v);
  a->adam_.set_steps(r.get<int64_t>());
  a->norm_.load(r);
  a->norm_fitted_ = r.get<uint8_t>() != 0;
  a->rng_ = r.get<Rng>();
  a->mixer_.load_state(r.get_vector<uint8_t>());
  a->updates_ = r.get<int64_t>();
  r.expect_done();
  return a;
}

}  // namespace tp
