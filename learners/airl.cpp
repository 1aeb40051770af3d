// AIRL discriminator training on rollouts against demonstrations, and the dense reward it gives.
#include "learners/airl.h"

#include <algorithm>
#include <numeric>
#include <optional>
#include <span>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "core/bytes.h"
#include "parallel/rank_seed.h"

namespace tp {
namespace {

// Version 3 stores the definition as a field record (core/fields.h); version 2 added the
// stabiliser options, the rollout counter, the noise stream and the R_d statistics to
// version 1. All three load.
constexpr const char* kMagic = "taskphase-airl-3";
constexpr const char* kMagicV2 = "taskphase-airl-2";
constexpr const char* kMagicV1 = "taskphase-airl-1";

// ---- Frozen legacy code: the definition's layout in state versions 1 and 2 ----
// History, not a second field list: these versions are never written again, and this reader
// must keep reading them exactly as they were written (positional fields, the dense form and
// norm as int32 values, version 2's options absent from version 1 and left at the values
// version 1 behaved as). Never add a field here.
AirlDef read_def_v1_v2(ByteReader& r, int version) {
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
  if (form < 0 || form > 2) throw std::runtime_error("AIRL state: unknown dense form");
  d.dense_form = static_cast<DenseForm>(form);
  d.dense_scale = r.get<double>();
  const std::string mixer = r.get_string();
  const std::optional<RewardMix> mix = enum_from_name<RewardMix>(mixer);
  if (!mix) throw std::runtime_error("AIRL state: unknown mixer '" + mixer + "'");
  d.mixer = *mix;
  d.normalize_obs = r.get<uint8_t>() != 0;
  d.obs_clip = r.get<double>();
  d.seed = r.get<uint64_t>();
  d.label_smoothing = 0.0;
  d.input_noise = 0.0;
  d.skip_above = 0.0;
  d.update_every = 1;
  d.grad_penalty = 0.0;
  d.gp_eps = 0.1;
  d.dense_norm = DenseNorm::none;
  if (version >= 2) {
    d.label_smoothing = r.get<double>();
    d.input_noise = r.get<double>();
    d.skip_above = r.get<double>();
    d.update_every = r.get<int32_t>();
    d.grad_penalty = r.get<double>();
    d.gp_eps = r.get<double>();
    const int32_t norm = r.get<int32_t>();
    if (norm != 0 && norm != 1) throw std::runtime_error("AIRL state: unknown dense norm");
    d.dense_norm = static_cast<DenseNorm>(norm);
    d.auc_expert = r.get<int32_t>();
  } else {
    d.auc_expert = 0;  // a version-1 run logged no AUC; keep its resumed log the same
  }
  return d;
}
// ---- End of frozen legacy code ----

void write_def(ByteWriter& w, const AirlDef& d) {
  write_field_record(w, d);
}

// Returns the state's format version (1, 2 or 3).
int check_magic(ByteReader& r) {
  const std::string m = r.get_string();
  if (m == kMagic) return 3;
  if (m == kMagicV2) return 2;
  if (m == kMagicV1) return 1;
  throw std::runtime_error("not an AIRL state (wrong header '" + m + "'; this build reads " +
                           kMagicV1 + ", " + kMagicV2 + " and " + kMagic + ")");
}

AirlDef read_def(ByteReader& r, int version) {
  if (version < 3) {
    const AirlDef d = read_def_v1_v2(r, version);
    check_field_ranges(d, "AIRL state");
    return d;
  }
  AirlDef d;
  read_field_record(r, d, "AIRL state");
  return d;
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

double ranking_auc(const double* pos, int64_t n_pos, const double* neg, int64_t n_neg) {
  if (n_pos < 1 || n_neg < 1) return 0.5;
  // Sort the union once; each positive counts the negatives below it (ties count half).
  std::vector<std::pair<double, uint8_t>> all;
  all.reserve(size_t(n_pos + n_neg));
  for (int64_t k = 0; k < n_pos; ++k) all.emplace_back(pos[k], 1);
  for (int64_t k = 0; k < n_neg; ++k) all.emplace_back(neg[k], 0);
  std::sort(all.begin(), all.end());
  double wins = 0.0, neg_below = 0.0;
  for (size_t a = 0; a < all.size();) {
    size_t b = a;
    double p = 0, n = 0;
    while (b < all.size() && all[b].first == all[a].first) {
      (all[b].second ? p : n) += 1;
      ++b;
    }
    wins += p * (neg_below + 0.5 * n);
    neg_below += n;
    a = b;
  }
  return wins / (double(n_pos) * double(n_neg));
}

AirlDef read_airl_def(const Config& c, int obs_dim, int act_dim, int n_envs) {
  AirlDef d;
  d.obs_dim = obs_dim;
  d.act_dim = act_dim;
  d.n_envs = n_envs;
  read_config_fields(c, d);
  return d;
}

// The per-batch work buffers for M transitions (both sides of a discriminator batch).
void Airl::size_rows(int M) {
  const size_t od = size_t(def_.obs_dim);
  s_.resize(od * M);
  s2_.resize(od * M);
  act_.resize(size_t(def_.act_dim) * M);
  logp_.resize(M);
  done_.resize(M);
  label_.resize(M);
}

void Airl::report(std::vector<std::pair<std::string, double>>& out) const {
  for_each_field(stats_, [&](const char* name, auto v, unsigned flags) {
    if (!(flags & kAirlReport)) return;
    if ((flags & kAirlIfSet) && v < 0) return;
    if ((flags & kAirlIfPenalty) && !(def_.grad_penalty > 0)) return;
    out.emplace_back(name, static_cast<double>(v));
  });
}

Airl::Airl(const AirlDef& def, std::shared_ptr<const ExpertBuffer> expert, int threads)
    : def_(def),
      expert_(std::move(expert)),
      disc_(def.obs_dim, def.hidden, def.gamma, def.precision),
      lane1_(def.obs_dim, def.hidden, def.gamma),
      pool_(threads >= 2 ? std::make_unique<ThreadPool>(2) : nullptr),
      norm_(def.obs_dim, def.normalize_obs, def.obs_clip),
      mixer_(def.n_envs, 0, enum_name(def.mixer)) {
  seed_streams(0);  // the sampling, noise and mixing streams, from def.seed
  if (!expert_ || expert_->size() < 1) throw std::invalid_argument("AIRL needs demonstrations");
  if (expert_->obs_dim() != def.obs_dim || expert_->act_dim() != def.act_dim) {
    throw std::invalid_argument("AIRL: demonstrations have obs/act size " +
                                std::to_string(expert_->obs_dim()) + "/" +
                                std::to_string(expert_->act_dim()) + ", the discriminator " +
                                std::to_string(def.obs_dim) + "/" + std::to_string(def.act_dim));
  }
  if (def.n_envs < 1 || def.batch < 1 || def.steps_per_update < 0 || def.update_every < 1)
    throw std::invalid_argument(
        "AIRL: n_envs, batch and update_every must be >= 1, steps_per_update >= 0");
  disc_.init(def.seed);
  adam_ = Adam<float>(disc_.params().size());
  // The demonstrations fix the input statistics; the first rollout is merged in before the first
  // step (so features constant in the demonstrations do not blow up) and they are frozen after.
  const Rollout& e = expert_->data();
  norm_.update(e.obs.data(), static_cast<int>(expert_->size()), static_cast<int>(expert_->size()));
}

void Airl::seed_streams(int rank) {
  const uint64_t seed = rank_seed(def_.seed, rank);
  rng_ = Rng::stream(seed, 0x4149524C, 0x53414D50);
  mixer_ = RewardMixer(def_.n_envs, derive_seed(seed, 0x4149524C, 0x4D4958), enum_name(def_.mixer));
  noise_rng_ = Rng::stream(seed, 0x4149524C, 0x4E4F4953);
}

void Airl::set_communicator(Communicator* comm) {
  Communicator* c = comm ? comm : &single_process();
  if (def_.batch % c->size() != 0)
    throw std::invalid_argument("AIRL: batch " + std::to_string(def_.batch) +
                                " must be a multiple of the " + std::to_string(c->size()) +
                                " ranks (each takes batch / ranks transitions per side)");
  comm_ = c;
  if (comm_->size() > 1 && updates_ == 0 && rollouts_ == 0 && !norm_fitted_)
    seed_streams(comm_->rank());
}

void Airl::average_gradient() {
  if (comm_->size() == 1) return;
  std::span<float> g(disc_.grads().data(), disc_.grads().size());
  comm_->allreduce_sum(g);
  const float inv = 1.0f / float(comm_->size());
  for (float& x : g) x *= inv;
}

void Airl::average_stats() {
  if (comm_->size() == 1) return;
  // One sum over the ranks for every averaged statistic (the AUCs are -1, off, on every rank
  // alike, and stay so).
  std::vector<double*> fields;
  for_each_field(stats_, [&](const char*, auto& v, unsigned flags) {
    if constexpr (std::is_same_v<std::decay_t<decltype(v)>, double>)
      if (flags & kAirlRankMean) fields.push_back(&v);
  });
  std::vector<double> v(fields.size());
  for (size_t k = 0; k < fields.size(); ++k) v[k] = *fields[k];
  comm_->allreduce_sum(std::span<double>(v));
  const double inv = 1.0 / comm_->size();
  for (size_t k = 0; k < fields.size(); ++k) *fields[k] = v[k] * inv;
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
  logp_rows_ += M;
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

void Airl::evaluate_gathered(int M, double noise) {
  norm_.normalize(s_.data(), M, s_.data());
  norm_.normalize(s2_.data(), M, s2_.data());
  if (noise > 0) {
    const size_t n = size_t(def_.obs_dim) * M;
    for (size_t k = 0; k < n; ++k) s_[k] += static_cast<float>(noise * noise_rng_.normal());
    for (size_t k = 0; k < n; ++k) s2_[k] += static_cast<float>(noise * noise_rng_.normal());
  }
  forward_lanes(M);
}

void Airl::backward_lanes(int M, const std::vector<double>& dl, std::vector<float>& acc) {
  run_lanes([&](int lane) {
    const int b = lane == 0 ? 0 : split_, n = lane == 0 ? split_ : M - split_;
    if (n <= 0) return;
    AirlDiscriminator<float>& d = lane == 0 ? disc_ : lane1_;
    d.backward_dlogit(&done_[b], &dl[b], n);
  });
  const float* g0 = disc_.grads().data();
  const float* g1 = lane1_.grads().data();
  const bool two = M - split_ > 0;
  acc.resize(disc_.grads().size());
  for (size_t k = 0; k < acc.size(); ++k) acc[k] += two ? g0[k] + g1[k] : g0[k];
}

void Airl::forward_lanes(int M) {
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
  // `batch` is the whole step's, over the ranks: each takes its share.
  const int M =
      static_cast<int>(std::min<int64_t>({def_.batch / comm_->size(), total, expert_->size()}));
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
  evaluate_gathered(2 * M, def_.input_noise);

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
  if (comm_->size() > 1) {
    // The skip decision must be the same on every rank: each makes the same collectives.
    double a[] = {acc.policy, acc.expert};
    comm_->allreduce_sum(std::span<double>(a));
    acc.policy = a[0] / comm_->size();
    acc.expert = a[1] / comm_->size();
  }
  stats_.logit_policy += sp / M;
  stats_.logit_expert += se / M;
  if (def_.skip_above > 0 && 0.5 * (acc.expert + acc.policy) >= def_.skip_above) {
    // The discriminator already wins on this batch: leave it where it is, so the policy can
    // catch up before it sharpens further. The loss is still reported.
    for (int j = 0; j < 2 * M; ++j) {
      double dl;
      acc.loss +=
          AirlDiscriminator<float>::bce(lg[j], label_[j] != 0, 1.0 / M, def_.label_smoothing, &dl);
    }
    acc.skipped = true;
    return acc;
  }
  if (def_.grad_penalty > 0) {
    acc.loss = gp_step(M);
  } else {
    // Rows [0, M) are the policy's and [M, 2M) the expert's; the lanes split at M, so each lane
    // weighs its samples by the whole batch's 1 / M.
    double lane_loss[2] = {0, 0};
    run_lanes([&](int lane) {
      const int b = lane == 0 ? 0 : split_, n = lane == 0 ? split_ : 2 * M - split_;
      AirlDiscriminator<float>& d = lane == 0 ? disc_ : lane1_;
      lane_loss[lane] =
          d.loss_and_grad(&done_[b], &label_[b], n, 1.0 / M, 1.0 / M, def_.label_smoothing);
    });
    acc.loss = lane_loss[0] + lane_loss[1];
    float* g = disc_.grads().data();
    const float* g1 = lane1_.grads().data();
    for (size_t k = 0; k < disc_.grads().size(); ++k) g[k] += g1[k];
  }
  average_gradient();
  adam_.step(disc_.params().data(), disc_.grads().data(), 1.0,
             AdamDef{def_.lr, 0.9, 0.999, def_.adam_eps});
  ++updates_;
  return acc;
}

// The BCE plus a penalty on the logit's input gradient, estimated by a finite difference along a
// random direction u ~ N(0, I) over (s, s'): E_u[(u . grad)^2] = |grad|^2, so
//   P = lambda * mean_j ((logit(x_j + eps u_j) - logit(x_j)) / eps)^2
// estimates lambda * mean |grad_x logit|^2 (over both sides) and needs first derivatives only.
// Rows [0, 2M) of s_, s2_ hold the normalised (and noised) inputs of the last forward.
double Airl::gp_step(int M) {
  const int n = 2 * M;
  const size_t rows = size_t(def_.obs_dim) * n;
  const double eps = def_.gp_eps, lam = def_.grad_penalty;
  s_base_.assign(s_.begin(), s_.begin() + rows);
  s2_base_.assign(s2_.begin(), s2_.begin() + rows);
  std::vector<float> base_logit(logit_.begin(), logit_.begin() + n);
  // Perturbed inputs and their logits.
  for (size_t k = 0; k < rows; ++k) s_[k] = s_base_[k] + float(eps * noise_rng_.normal());
  for (size_t k = 0; k < rows; ++k) s2_[k] = s2_base_[k] + float(eps * noise_rng_.normal());
  std::vector<float> s_pert(s_.begin(), s_.begin() + rows),
      s2_pert(s2_.begin(), s2_.begin() + rows);
  forward_lanes(n);
  std::vector<double> c(n), dl(n);
  double loss = 0.0, pen = 0.0;
  for (int j = 0; j < n; ++j) {
    const double d = (double(logit_[j]) - double(base_logit[j])) / eps;
    pen += lam * d * d / n;
    c[j] = 2.0 * lam * d / (eps * n);  // dP / d logit(x + eps u); the base point gets -c
  }
  // Base point: BCE plus the penalty's -c.
  std::copy(s_base_.begin(), s_base_.end(), s_.begin());
  std::copy(s2_base_.begin(), s2_base_.end(), s2_.begin());
  forward_lanes(n);
  for (int j = 0; j < n; ++j) {
    double g;
    loss +=
        AirlDiscriminator<float>::bce(logit_[j], label_[j] != 0, 1.0 / M, def_.label_smoothing, &g);
    dl[j] = g - c[j];
  }
  gp_grads_.assign(disc_.grads().size(), 0.0f);
  backward_lanes(n, dl, gp_grads_);
  // Perturbed point: +c.
  std::copy(s_pert.begin(), s_pert.end(), s_.begin());
  std::copy(s2_pert.begin(), s2_pert.end(), s2_.begin());
  forward_lanes(n);
  backward_lanes(n, c, gp_grads_);
  std::copy(gp_grads_.begin(), gp_grads_.end(), disc_.grads().begin());
  stats_.disc_gp += pen;
  return loss + pen;
}

void Airl::rollout_scores(const Rollout& ro, std::vector<double>& r, std::vector<double>& f) {
  const size_t total = size_t(ro.T) * ro.N;
  r.resize(total);
  f.resize(total);
  const int chunk = std::max(1, std::min<int>(def_.batch, 8192));
  const size_t od = size_t(def_.obs_dim);
  s_.resize(od * chunk);
  s2_.resize(od * chunk);
  logp_.resize(chunk);
  done_.resize(chunk);
  label_.resize(chunk);
  std::vector<int64_t> idx(chunk);
  for (size_t b = 0; b < total; b += chunk) {
    const int M = static_cast<int>(std::min<size_t>(chunk, total - b));
    for (int j = 0; j < M; ++j) idx[j] = int64_t(b) + j;
    gather_policy(ro, idx.data(), M);
    evaluate_gathered(M);
    for (int j = 0; j < M; ++j) {
      r[b + j] = dense_reward(def_.dense_form, f_[j], logit_[j], 1.0);
      f[b + j] = f_[j];
    }
  }
}

void Airl::expert_scores(BatchPolicy& policy, int64_t max_expert, std::vector<double>& r,
                         std::vector<double>& f) {
  const int64_t E = std::min(expert_->size(), std::max<int64_t>(max_expert, 1));
  r.resize(size_t(E));
  f.resize(size_t(E));
  const int chunk = std::max(1, std::min(def_.batch, 8192));
  std::vector<int64_t> idx(chunk);
  for (int64_t b = 0; b < E; b += chunk) {
    const int M = static_cast<int>(std::min<int64_t>(chunk, E - b));
    size_rows(M);
    for (int j = 0; j < M; ++j) idx[j] = (b + j) * expert_->size() / E;
    gather_expert(*expert_, idx.data(), M, policy);
    evaluate_gathered(M);
    for (int j = 0; j < M; ++j) {
      r[b + j] = dense_reward(def_.dense_form, f_[j], logit_[j], 1.0);
      f[b + j] = f_[j];
    }
  }
}

Airl::RankingAuc Airl::auc_against(const Rollout& ro, BatchPolicy& policy, int64_t max_expert) {
  std::vector<double> pr, pf, er, ef;
  rollout_scores(ro, pr, pf);
  expert_scores(policy, max_expert, er, ef);
  RankingAuc a;
  a.dense = ranking_auc(er.data(), int64_t(er.size()), pr.data(), int64_t(pr.size()));
  a.f = ranking_auc(ef.data(), int64_t(ef.size()), pf.data(), int64_t(pf.size()));
  return a;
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
  const double flops_before = disc_.flops() + lane1_.flops();
  const int64_t logp_rows_before = logp_rows_;
  dense_.assign(total, 0.0f);
  if (1.0 - beta > 0.0) {
    if (updates_ == 0 && !norm_fitted_) {
      norm_.update(ro.obs.data(), static_cast<int>(total), static_cast<int>(total), comm_);
      norm_fitted_ = true;
    }
    // update_every = k trains on every k-th rollout only (the first one included).
    const bool train = rollouts_ % def_.update_every == 0;
    const bool warming = rollouts_ < def_.warmup;
    ++rollouts_;
    for (int k = 0; train && k < def_.steps_per_update; ++k) {
      const AirlAccuracy a = train_step(ro, policy);
      stats_.disc_loss += a.loss;
      stats_.disc_acc_expert += a.expert;
      stats_.disc_acc_policy += a.policy;
      stats_.disc_skipped += a.skipped ? 1 : 0;
      ++stats_.disc_steps;
    }
    if (stats_.disc_steps > 0) {
      const double n = stats_.disc_steps;
      stats_.disc_loss /= n;
      stats_.disc_acc_expert /= n;
      stats_.disc_acc_policy /= n;
      stats_.logit_expert /= n;
      stats_.logit_policy /= n;
      const int taken = stats_.disc_steps - stats_.disc_skipped;
      stats_.disc_gp = taken > 0 ? stats_.disc_gp / taken : 0.0;
    }
    // R_d of every step with the updated discriminator and the stored log-probs.
    rollout_scores(ro, raw_, fr_);
    double raw_sum = 0.0;
    for (size_t k = 0; k < total; ++k) raw_sum += raw_[k];
    stats_.dense_raw_mean = total ? raw_sum / double(total) : 0.0;
    double shift = 0.0, inv = 1.0;
    if (def_.dense_norm == DenseNorm::running && total > 0) {
      if (comm_->size() == 1) {
        dense_rms_.update(raw_.data(), static_cast<int>(total));
      } else {
        // Every rank's rollout as one batch, in rank order.
        double mine[3];
        RunningMeanStd::summarize(raw_.data(), static_cast<int>(total), 1, mine);
        std::vector<double> all(3 * size_t(comm_->size()));
        comm_->allgather(std::span<const double>(mine), all);
        dense_rms_.merge_summaries(all.data(), comm_->size());
      }
      shift = dense_rms_.mean()[0];
      inv = 1.0 / std::sqrt(dense_rms_.var()[0] + 1e-8);
    }
    double sum = 0.0;
    for (size_t k = 0; k < total; ++k) {
      const double r = def_.dense_norm == DenseNorm::running ? (raw_[k] - shift) * inv : raw_[k];
      dense_[k] = static_cast<float>(def_.dense_scale * r);
      sum += dense_[k];
    }
    stats_.dense_reward_mean = total ? sum / double(total) : 0.0;
    if (warming) {
      // Statistics and AUC still describe the discriminator; the learner sees R_f only.
      std::fill(dense_.begin(), dense_.end(), 0.0f);
      stats_.dense_weight = 0.0;
    }
    if (def_.auc_expert > 0 && total > 0) {
      expert_scores(policy, def_.auc_expert, auc_r_, auc_f_);
      stats_.dense_auc =
          ranking_auc(auc_r_.data(), int64_t(auc_r_.size()), raw_.data(), int64_t(total));
      stats_.f_auc = ranking_auc(auc_f_.data(), int64_t(auc_f_.size()), fr_.data(), int64_t(total));
    }
  }
  mixer_.mix(ro.T, beta, dense_.data(), ro.env_rewards.data(), ro.rewards.data());
  double mixed = 0.0;
  for (size_t k = 0; k < total; ++k) mixed += ro.rewards[k];
  stats_.mixed_reward_mean = total ? mixed / double(total) : 0.0;
  stats_.updates = updates_;
  stats_.disc_gflop = (disc_.flops() + lane1_.flops() - flops_before) * 1e-9;
  stats_.logp_rows = logp_rows_ - logp_rows_before;
  average_stats();
}

void Airl::reward(const float* obs, const float* next_obs, const uint8_t* done, const float* logp,
                  int n, float* r_d, float* f_out) {
  const size_t od = size_t(def_.obs_dim);
  const int chunk = std::max(1, std::min(def_.batch, 8192));
  const bool norm = def_.dense_norm == DenseNorm::running;
  const double shift = norm ? dense_rms_.mean()[0] : 0.0;
  const double inv = norm ? 1.0 / std::sqrt(dense_rms_.var()[0] + 1e-8) : 1.0;
  for (int b = 0; b < n; b += chunk) {
    const int M = std::min(chunk, n - b);
    s_.assign(obs + size_t(b) * od, obs + size_t(b + M) * od);
    s2_.assign(next_obs + size_t(b) * od, next_obs + size_t(b + M) * od);
    done_.assign(done + b, done + b + M);
    logp_.assign(logp + b, logp + b + M);
    evaluate_gathered(M);
    for (int j = 0; j < M; ++j) {
      const double raw = dense_reward(def_.dense_form, f_[j], logit_[j], 1.0);
      r_d[b + j] = static_cast<float>(def_.dense_scale * (norm ? (raw - shift) * inv : raw));
      if (f_out) f_out[b + j] = f_[j];
    }
  }
}

AirlAccuracy Airl::accuracy(const Rollout& ro, const ExpertBuffer& expert, BatchPolicy& policy,
                            int64_t max_expert) {
  if (expert.obs_dim() != def_.obs_dim || expert.act_dim() != def_.act_dim)
    throw std::invalid_argument("AIRL: demonstrations of the wrong obs/act size");
  AirlAccuracy acc;
  const int chunk = std::max(1, std::min(def_.batch, 8192));
  // Policy side: every transition of the rollout.
  const int64_t total = int64_t(ro.T) * ro.N;
  double loss_p = 0.0, hit_p = 0.0;
  std::vector<int64_t> idx(chunk);
  for (int64_t b = 0; b < total; b += chunk) {
    const int M = static_cast<int>(std::min<int64_t>(chunk, total - b));
    size_rows(M);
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
    size_rows(M);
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
  w.put<int64_t>(rollouts_);
  w.put<Rng>(noise_rng_);
  dense_rms_.save(w);
  return w.take();
}

AirlDef Airl::peek_def(const std::vector<uint8_t>& bytes, int64_t* expert_size) {
  ByteReader r(bytes, "AIRL state");
  const int version = check_magic(r);
  AirlDef d = read_def(r, version);
  const int64_t n = r.get<int64_t>();
  if (expert_size) *expert_size = n;
  return d;
}

std::unique_ptr<Airl> Airl::load(const std::vector<uint8_t>& bytes,
                                 std::shared_ptr<const ExpertBuffer> expert, int threads) {
  ByteReader r(bytes, "AIRL state");
  const int version = check_magic(r);
  const AirlDef def = read_def(r, version);
  auto a = std::make_unique<Airl>(def, std::move(expert), threads);
  const int64_t size = r.get<int64_t>();
  const double sum = r.get<double>();
  if (size != a->expert_->size() || sum != a->expert_->checksum())
    throw std::runtime_error(
        "AIRL state: the demonstrations differ from the ones it was trained with (" +
        std::to_string(a->expert_->size()) + " transitions of checksum " +
        std::to_string(a->expert_->checksum()) + ", it was trained on " + std::to_string(size) +
        " of checksum " + std::to_string(sum) + ")");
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
  if (version >= 2) {
    a->rollouts_ = r.get<int64_t>();
    a->noise_rng_ = r.get<Rng>();
    a->dense_rms_.load(r);
  } else {
    a->rollouts_ = 0;  // version 1 has update_every = 1, for which the count does not matter
  }
  r.expect_done();
  return a;
}

}  // namespace tp
