// PPO: reward normalisation, GAE, epochs of shuffled minibatches, global clip and Adam.
#include "learners/ppo.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <fstream>
#include <initializer_list>
#include <span>
#include <stdexcept>
#include <string>

#include "core/bytes.h"
#include "core/sealed.h"
#include "learners/gae.h"

namespace tp {

namespace {

constexpr uint32_t kPpoMagic = 0x4F505054;  // "TPPO"
// 2: demo_likelihood, demo_injected, update_obs_norm; 3: the guide term; 4: the definition as
// field records (core/fields.h), so later options need no new version
constexpr uint32_t kPpoVersion = 4;
constexpr size_t kParamBlock = 16384;     // fixed blocks for the norm and Adam passes
constexpr const char* kRndExtra = "rnd";  // the extra holding RND's state (learners/rnd.h)

}  // namespace

PpoDef read_ppo_def(const Config& c, int obs_dim, int act_dim) {
  PpoDef d;
  d.net.obs_dim = obs_dim;
  d.net.act_dim = act_dim;
  // The network's option without a generic reading (TP_ACTOR_CRITIC_FIELDS).
  d.net.shared = c.choice("topology", "shared", {"shared", "separate"}) == "shared";
  read_config_fields(c, d.net);
  read_config_fields(c, d.loss);
  // value_clip = true is the older spelling of value_loss = clipped: it sets that key's default,
  // and the two may not disagree.
  const bool value_clip = c.flag("value_clip", false);
  if (value_clip) d.value_loss = ValueLoss::clipped;
  read_config_fields(c, d);
  if (c.has("value_clip") && c.has("value_loss") &&
      value_clip != (d.value_loss == ValueLoss::clipped))
    throw ConfigError("config keys 'value_clip' and 'value_loss' disagree; give one of them");
  d.net.seed = derive_seed(d.seed, 0x4E4554);  // "NET"
  // rnd = true takes the defaults; a table rnd = {...} arrives as rnd.KEY entries.
  bool rnd_keys = false;
  for (const auto& [k, v] : c.values()) rnd_keys |= k.rfind("rnd.", 0) == 0;
  d.rnd.on = c.flag("rnd", rnd_keys);
  if (!d.rnd.on && rnd_keys)
    throw ConfigError("config key 'rnd' is false but rnd options were given");
  if (d.rnd.on) read_rnd_def(c, d.rnd);
  d.net.int_value = d.rnd.on;
  return d;
}

namespace {

// Checkpoint format 4 and later: the network's, the loss head's and PPO's own field records.
void encode_ppo_def(ByteWriter& w, const PpoDef& d) {
  write_field_record(w, d.net);
  write_field_record(w, d.loss);
  write_field_record(w, d);
}

PpoDef decode_ppo_def(ByteReader& r) {
  PpoDef d;
  read_field_record(r, d.net, "PPO checkpoint: network");
  read_field_record(r, d.loss, "PPO checkpoint: loss");
  read_field_record(r, d, "PPO checkpoint");
  return d;
}

// ---- Frozen legacy code: the definition's layout in checkpoint versions 1 to 3 ----
// History, not a second field list: these versions are never written again, and this reader
// must keep reading them exactly as they were written (positional fields, enums as their
// int32 values, later versions' fields absent from earlier ones and left at the defaults they
// had then). Never add a field here.
PpoDef decode_ppo_def_v1_to_v3(ByteReader& r, uint32_t version) {
  PpoDef d;
  d.net.obs_dim = r.get<int32_t>();
  d.net.act_dim = r.get<int32_t>();
  d.net.hidden = r.get_vector<int>();
  d.net.activation = static_cast<Activation>(r.get<int32_t>());
  d.net.shared = r.get<uint8_t>() != 0;
  d.net.log_std_init = r.get<double>();
  d.net.normalize_obs = r.get<uint8_t>() != 0;
  d.net.obs_clip = r.get<double>();
  d.net.seed = r.get<uint64_t>();
  for (double* v : {&d.gamma, &d.lam, &d.lr, &d.adam_eps, &d.loss.clip, &d.loss.ent_coef,
                    &d.vf_coef, &d.max_grad_norm, &d.vf_clip, &d.reward_clip, &d.loss.logz_weight,
                    &d.loss.rho_bar, &d.target_kl})
    *v = r.get<double>();
  d.epochs = r.get<int32_t>();
  d.minibatch = r.get<int32_t>();
  d.value_loss = static_cast<ValueLoss>(r.get<int32_t>());
  d.normalize_reward = r.get<uint8_t>() != 0;
  d.loss.normalize_adv = r.get<uint8_t>() != 0;
  d.loss.demo = static_cast<DemoTerm>(r.get<int32_t>());
  d.loss.norm = static_cast<IsNorm>(r.get<int32_t>());
  d.seed = r.get<uint64_t>();
  // Version 1 had none of these; its builds behaved as the values below.
  d.loss.likelihood = DemoLikelihood::gaussian;
  d.loss.injected = DemoInjected::in;
  d.update_obs_norm = true;
  d.critic_warmup = 0;
  d.demo_logp = DemoLogp::behaviour;
  if (version >= 2) {
    d.loss.likelihood = static_cast<DemoLikelihood>(r.get<int32_t>());
    d.loss.injected = static_cast<DemoInjected>(r.get<int32_t>());
    d.update_obs_norm = r.get<uint8_t>() != 0;
    d.critic_warmup = r.get<int32_t>();
    d.demo_logp = static_cast<DemoLogp>(r.get<int32_t>());
  }
  // Versions 1 and 2 had no guide term: off.
  d.guide_coef = 0.0;
  d.guide_decay = 1.0;
  d.guide_on = GuideOn::demo;
  d.guide_loss = BcLoss::nll_clipped;
  if (version >= 3) {
    d.guide_coef = r.get<double>();
    d.guide_decay = r.get<double>();
    d.guide_on = static_cast<GuideOn>(r.get<int32_t>());
    d.guide_loss = static_cast<BcLoss>(r.get<int32_t>());
  }
  return d;
}
// ---- End of frozen legacy code ----

// The definition PPO runs with: RND's sizes and seed filled in, and the network's intrinsic head
// exactly when RND is on.
PpoDef complete_def(PpoDef d, int n_envs) {
  d.net.int_value = d.rnd.on;
  if (d.rnd.on) {
    d.rnd.obs_dim = d.net.obs_dim;
    d.rnd.n_envs = n_envs;
    d.rnd.seed = derive_seed(d.seed, 0x524E44);  // "RND"
  }
  return d;
}

// Explained variance of the value targets `ret` by the values `v`, over the whole batch (every
// rank's, with a communicator of more than one rank).
double explained_variance(int B, const float* ret, const float* v, Communicator* comm = nullptr) {
  const bool across = comm && comm->size() > 1;
  double sr = 0, se = 0, rows = B;
  for (int i = 0; i < B; ++i) sr += ret[i], se += double(ret[i]) - double(v[i]);
  if (across) {
    double s[3] = {sr, se, rows};
    comm->allreduce_sum(s);
    sr = s[0], se = s[1], rows = s[2];
  }
  const double mr = sr / rows, me = se / rows;
  double vr = 0, ve = 0;
  for (int i = 0; i < B; ++i) {
    const double e = double(ret[i]) - double(v[i]) - me;
    vr += (double(ret[i]) - mr) * (double(ret[i]) - mr);
    ve += e * e;
  }
  if (across) {
    double s[2] = {vr, ve};
    comm->allreduce_sum(s);
    vr = s[0], ve = s[1];
  }
  return vr > 0 ? 1.0 - ve / vr : 0.0;
}

}  // namespace

Ppo::Ppo(const PpoDef& def, int n_envs, ThreadPool* pool)
    : def_(complete_def(def, n_envs)),
      n_envs_(n_envs),
      pool_(pool),
      policy_(def_.net, pool),
      adam_(policy_.params().size()),
      reward_norm_(n_envs, def.gamma, def.normalize_reward, def.reward_clip),
      rng_(Rng::stream(def.seed, 0x50504F, 0)) {
  if (n_envs < 1) throw std::invalid_argument("PPO needs at least one environment instance");
  const size_t nb = (policy_.params().size() + kParamBlock - 1) / kParamBlock;
  partial_.assign(nb, 0.0);
  for (const auto& b : policy_.layout())
    for (const char* critic : {"critic.", "value_head.", "int_critic.", "int_value_head."})
      if (b.name.rfind(critic, 0) == 0) critic_ranges_.emplace_back(b.offset, b.offset + b.size);
  if (def_.rnd.on) rnd_ = std::make_unique<Rnd>(def_.rnd);
}

void Ppo::set_communicator(Communicator* comm) {
  Communicator* c = comm ? comm : &single_process();
  if (c->size() > 1 && rnd_)
    throw ConfigError("ppo option 'rnd' is not supported in data-parallel training (" +
                      std::to_string(c->size()) +
                      " ranks): its predictor and intrinsic statistics are per rank");
  comm_ = c;
}

namespace {

std::string describe_network(const ActorCriticDef& n) {
  std::string h;
  for (int w : n.hidden) h += (h.empty() ? "" : ",") + std::to_string(w);
  return "obs " + std::to_string(n.obs_dim) + ", act " + std::to_string(n.act_dim) + ", hidden " +
         h + (n.shared ? ", shared" : ", separate") + (n.int_value ? ", intrinsic head" : "");
}

}  // namespace

void Ppo::init_from(const Ppo& from) {
  const ActorCriticDef &a = from.def_.net, &b = def_.net;
  if (a.obs_dim != b.obs_dim || a.act_dim != b.act_dim || a.hidden != b.hidden ||
      a.shared != b.shared || a.int_value != b.int_value ||
      from.policy_.params().size() != policy_.params().size())
    throw std::runtime_error("the network to start from (" + describe_network(a) +
                             ") is not this learner's (" + describe_network(b) + ")");
  policy_.params() = from.policy_.params();
  policy_.obs_normalizer().stats() = from.policy_.obs_normalizer().stats();
  policy_.obs_normalizer().refresh();
  reward_norm_.set_stats(from.reward_norm_.stats());
}

void Ppo::sum_over_ranks(std::span<double> v) {
  if (comm_->size() > 1) comm_->allreduce_sum(v);
}

void Ppo::average_gradients() {
  std::vector<float>& g = policy_.grads();
  comm_->allreduce_sum(std::span<float>(g));
  const float inv = 1.0f / float(comm_->size());
  for (float& x : g) x *= inv;
}

std::pair<double, double> Ppo::live_option_range(const char* key) {
  const PpoDef d;
  if (auto r = field_range(d, key)) return *r;
  if (auto r = field_range(d.loss, key)) return *r;
  throw std::logic_error(std::string("live option '") + key + "' has no field");
}

void Ppo::set(const Config& c) {
  for (const char* key : kLiveOptions) {
    if (!c.has(key)) continue;
    if (!set_field_by_key(def_, c, key) && !set_field_by_key(def_.loss, c, key))
      throw std::logic_error(std::string("live option '") + key + "' has no field");
  }
}

PpoStats Ppo::update(const Rollout& ro) {
  const int T = ro.T, N = ro.N, od = ro.obs_dim, B = T * N;
  if (N != n_envs_)
    throw std::invalid_argument("PPO was made for " + std::to_string(n_envs_) +
                                " instances, the rollout has " + std::to_string(N));
  if (od != policy_.obs_dim() || ro.act_dim != policy_.act_dim())
    throw std::invalid_argument("rollout obs/act sizes do not match the policy");
  const bool across = comm_->size() > 1;
  if (across) {
    // Every collective below assumes the same shapes on every rank; a mismatch would hang.
    const double mine[2] = {double(T), double(N)};
    std::vector<double> all(size_t(2) * comm_->size());
    comm_->allgather(mine, all);
    for (int k = 0; k < comm_->size(); ++k)
      if (all[2 * k] != T || all[2 * k + 1] != N)
        throw std::invalid_argument(
            "data-parallel PPO needs the same rollout size on every rank: rank " +
            std::to_string(comm_->rank()) + " has " + std::to_string(T) + " x " +
            std::to_string(N) + ", rank " + std::to_string(k) + " has " +
            std::to_string(int(all[2 * k])) + " x " + std::to_string(int(all[2 * k + 1])));
  }
  const auto t0 = std::chrono::steady_clock::now();
  obs_.resize(size_t(B) * od);
  rew_.resize(B);
  adv_.resize(B);
  ret_.resize(B);
  policy_.obs_normalizer().normalize(ro.obs.data(), B, obs_.data());
  reward_norm_.apply(T, N, ro.rewards.data(), ro.terminated.data(), ro.truncated.data(),
                     rew_.data(), comm_);
  compute_gae(T, N, rew_.data(), ro.values.data(), ro.terminated.data(), ro.truncated.data(),
              ro.final_values.data(), ro.last_values.data(), def_.gamma, def_.lam, adv_.data(),
              ret_.data());
  if (rnd_) {
    for (auto* v : {&int_rew_, &int_val_, &int_adv_, &int_ret_}) v->resize(B);
    int_last_.resize(N);
    last_norm_.resize(size_t(N) * od);
    rnd_->prepare(ro, int_rew_.data());
    // V_int of the rollout with the parameters and statistics that collected it (the collector
    // asks for the extrinsic value only).
    policy_.int_value(obs_.data(), B, int_val_.data());
    policy_.obs_normalizer().normalize(ro.last_obs.data(), N, last_norm_.data());
    policy_.int_value(last_norm_.data(), N, int_last_.data());
    intrinsic_gae(T, N, int_rew_.data(), int_val_.data(), int_last_.data(), def_.rnd.int_gamma,
                  def_.lam, int_adv_.data(), int_ret_.data());
    for (int k = 0; k < B; ++k)
      adv_[k] = static_cast<float>(def_.rnd.ext_coef * double(adv_[k]) +
                                   def_.rnd.int_coef * double(int_adv_[k]));
  }
  PpoBatch b;
  b.B = B;
  b.obs = obs_.data();
  b.act = ro.actions.data();
  b.logp = ro.logp.data();
  if (def_.demo_logp == DemoLogp::policy) {
    logp_ = ro.logp;
    old_policy_logp(ro);
    b.logp = logp_.data();
  }
  b.values = ro.values.data();
  b.adv = adv_.data();
  b.ret = ret_.data();
  b.demo = ro.demo.data();
  if (needs_expert_labels()) {
    if (ro.expert_actions.size() != ro.actions.size())
      throw std::invalid_argument(
          "ppo guide_on=all needs the demonstrator's label on every step; the rollout has none");
    b.expert = ro.expert_actions.data();
  }
  if (rnd_) {
    b.int_values = int_val_.data();
    b.int_ret = int_ret_.data();
  }
  const double prepare =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  PpoStats st = train(b);
  st.prepare_seconds = prepare;
  size_t nd = 0;
  for (uint8_t d : ro.demo) nd += d != 0;
  st.demo_share = B > 0 ? double(nd) / B : 0.0;
  if (across) {
    double s = st.demo_share;
    comm_->allreduce_sum(std::span<double>(&s, 1));
    st.demo_share = s / comm_->size();
  }
  if (def_.update_obs_norm) policy_.obs_normalizer().update(ro.obs.data(), B, N, comm_);
  st.reward_scale = 1.0 / std::sqrt(reward_norm_.var() + 1e-8);
  if (!def_.normalize_reward) st.reward_scale = 1.0;
  if (rnd_) {
    RndStats r = rnd_->stats();
    r.int_value_loss = st.rnd.int_value_loss;
    r.predictor_loss = st.rnd.predictor_loss;
    r.predictor_share = st.rnd.predictor_share;
    r.int_explained_variance = explained_variance(B, int_ret_.data(), int_val_.data());
    st.rnd = r;
    st.rnd_on = true;
  }
  return st;
}

void Ppo::old_policy_logp(const Rollout& ro) {
  // log pi_old of each demonstrator row's action, from the parameters that collected the rollout
  // (training has not started), on the same normalised observations the loss will see.
  const int od = policy_.obs_dim(), A = policy_.act_dim();
  std::vector<int> rows;
  for (int k = 0; k < int(ro.demo.size()); ++k)
    if (ro.demo[k] != 0) rows.push_back(k);
  constexpr int kChunk = 4096;
  std::vector<float> buf;
  for (size_t s = 0; s < rows.size(); s += kChunk) {
    const int n = int(std::min<size_t>(kChunk, rows.size() - s));
    buf.resize(size_t(n) * od);
    for (int j = 0; j < n; ++j)
      std::memcpy(&buf[size_t(j) * od], &obs_[size_t(rows[s + j]) * od], sizeof(float) * od);
    policy_.forward(buf.data(), n, true, false);
    const float* m = policy_.mean();
    for (int j = 0; j < n; ++j) {
      const float* a = ro.actions.data() + size_t(rows[s + j]) * A;
      logp_[rows[s + j]] =
          static_cast<float>(def_.loss.likelihood == DemoLikelihood::clipped
                                 ? clipped_logp(A, a, m + size_t(j) * A, policy_.log_std())
                                 : gaussian_logp(A, a, m + size_t(j) * A, policy_.log_std()));
    }
  }
}

PpoStats Ppo::train(const PpoBatch& b) {
  const auto t0 = std::chrono::steady_clock::now();
  const int B = b.B, od = policy_.obs_dim(), A = policy_.act_dim();
  const int M = std::min(def_.minibatch, B);
  mb_obs_.resize(size_t(M) * od);
  mb_act_.resize(size_t(M) * A);
  dmean_.resize(size_t(M) * A);
  for (auto* v : {&mb_logp_, &mb_val_, &mb_adv_, &mb_ret_, &dvalue_}) v->resize(M);
  mb_demo_.resize(M);
  if (rnd_) {
    if (!b.int_values || !b.int_ret)
      throw std::invalid_argument("PPO with RND needs the intrinsic values and targets");
    for (auto* v : {&mb_ival_, &mb_iret_, &dint_}) v->resize(M);
  }
  if (guide_weight() > 0) {
    g_mean_.resize(size_t(M) * A);
    g_act_.resize(size_t(M) * A);
    g_dmean_.resize(size_t(M) * A);
    g_dls_.resize(A);
    g_rows_.resize(M);
  }
  perm_.resize(B);
  PpoStats acc;
  if (rnd_ && comm_->size() > 1)
    throw ConfigError("ppo option 'rnd' is not supported in data-parallel training");
  acc.explained_variance = explained_variance(B, b.ret, b.values, comm_);
  for (int e = 0; e < def_.epochs; ++e) {
    // One permutation per epoch (Fisher-Yates from the learner's stream), cut into disjoint
    // minibatches; a short last minibatch is dropped only if the batch does not divide.
    for (int i = 0; i < B; ++i) perm_[i] = i;
    for (int i = B - 1; i > 0; --i) std::swap(perm_[i], perm_[rng_.uniform_int(0, i)]);
    double kl_epoch = 0;
    int steps = 0;
    for (int s = 0; s + M <= B; s += M) {
      minibatch_step(b, perm_.data() + s, M, acc, kl_epoch);
      ++steps;
    }
    acc.epochs = e + 1;
    if (def_.target_kl > 0 && comm_->size() > 1) {
      // Every rank must take the same decision: on the ranks' mean kl.
      sum_over_ranks(std::span<double>(&kl_epoch, 1));
      kl_epoch /= comm_->size();
    }
    if (def_.target_kl > 0 && steps > 0 && kl_epoch / steps > def_.target_kl) break;
  }
  const double n = std::max(acc.minibatch_steps, 1);
  const std::initializer_list<double*> means = {
      &acc.policy_loss, &acc.value_loss, &acc.entropy,         &acc.total_loss,   &acc.approx_kl,
      &acc.clip_frac,   &acc.grad_norm,  &acc.demo_rho_mean,   &acc.demo_clipped, &acc.demo_ess,
      &acc.demo_logp,   &acc.demo_z,     &acc.demo_loss_share, &acc.guide_loss,   &acc.guide_share};
  for (double* v : means) *v /= n;
  if (comm_->size() > 1) {
    // The reported means are the ranks' means of their minibatch means (grad_norm and demo_z are
    // already equal on every rank); ratio_limited is a count over all rows, demo_rho_max a
    // maximum.
    const int K = comm_->size();
    std::vector<double> v;
    for (double* p : means) v.push_back(*p);
    v.push_back(double(acc.ratio_limited));
    sum_over_ranks(v);
    size_t i = 0;
    for (double* p : means) *p = v[i++] / K;
    acc.ratio_limited = static_cast<int64_t>(v[i]);
    std::vector<double> mx(K);
    comm_->allgather(std::span<const double>(&acc.demo_rho_max, 1), mx);
    acc.demo_rho_max = *std::max_element(mx.begin(), mx.end());
  }
  for (double* v : {&acc.rnd.int_value_loss, &acc.rnd.predictor_loss, &acc.rnd.predictor_share})
    *v /= n;
  acc.lr = def_.lr;
  acc.ent_coef = def_.loss.ent_coef;
  acc.guide_coef = guide_weight();
  acc.log_std.assign(policy_.log_std(), policy_.log_std() + A);
  acc.seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  acc.samples_per_s = acc.seconds > 0 ? double(acc.epochs) * B / acc.seconds : 0.0;
  ++iteration_;
  return acc;
}

void Ppo::minibatch_step(const PpoBatch& b, const int* idx, int M, PpoStats& acc,
                         double& kl_epoch) {
  const int od = policy_.obs_dim(), A = policy_.act_dim();
  for (int j = 0; j < M; ++j) {
    const int k = idx[j];
    std::memcpy(&mb_obs_[size_t(j) * od], b.obs + size_t(k) * od, sizeof(float) * od);
    std::memcpy(&mb_act_[size_t(j) * A], b.act + size_t(k) * A, sizeof(float) * A);
    mb_logp_[j] = b.logp[k];
    mb_val_[j] = b.values[k];
    mb_adv_[j] = b.adv[k];
    mb_ret_[j] = b.ret[k];
    mb_demo_[j] = b.demo ? b.demo[k] : 0;
  }
  if (rnd_)
    for (int j = 0; j < M; ++j) mb_ival_[j] = b.int_values[idx[j]], mb_iret_[j] = b.int_ret[idx[j]];
  // The guide term's rows and labels: the scripted demonstrator steps (their executed action is
  // the script's), or every row with its expert label.
  const double gw = guide_weight();
  int gm = 0;
  if (gw > 0) {
    for (int j = 0; j < M; ++j) {
      const float* label = nullptr;
      if (def_.guide_on == GuideOn::all && b.expert) {
        label = b.expert + size_t(idx[j]) * A;
      } else if (def_.guide_on == GuideOn::demo && mb_demo_[j] == 1) {
        label = &mb_act_[size_t(j) * A];
      }
      if (!label) continue;
      if (def_.guide_filter == GuideFilter::advantage && mb_demo_[j] == 0 && mb_adv_[j] > 0)
        continue;
      std::memcpy(&g_act_[size_t(gm) * A], label, sizeof(float) * A);
      g_rows_[gm++] = j;
    }
  }
  auto guide = [&](const float* mean) {
    if (gm == 0) return;
    add_guide(mean, M, gw, dmean_.data(), policy_.log_std_grad(), acc, gm);
  };
  PolicyBatch<float> pb;
  pb.M = M;
  pb.A = A;
  pb.log_std = policy_.log_std();
  pb.act = mb_act_.data();
  pb.logp_b = mb_logp_.data();
  pb.adv = mb_adv_.data();
  pb.demo = b.demo ? mb_demo_.data() : nullptr;
  pb.across = comm_->size() > 1 ? comm_ : nullptr;
  PolicyLossStats ps;
  const double clip_v = def_.value_loss == ValueLoss::clipped_only ? def_.vf_clip : def_.loss.clip;
  double lp = 0, lv = 0, lvi = 0, norm = 0;
  // RND's intrinsic head: the same value loss on its own targets, weighted by vf_coef.
  auto int_value_loss = [&] {
    if (!rnd_) return;
    lvi = value_loss(M, policy_.int_values(), mb_ival_.data(), mb_iret_.data(), def_.value_loss,
                     clip_v, def_.vf_coef, dint_.data());
  };
  float* dint = rnd_ ? dint_.data() : nullptr;
  if (policy_.separate()) {
    // One dispatch: the actor's forward, policy loss, backward and squared-gradient sum on one
    // lane, the critic's on the other; the two partial sums are added in a fixed order.
    double sq[2] = {0, 0};
    const float* g = policy_.grads().data();
    const size_t ls = policy_.log_std_offset(), end = policy_.grads().size();
    policy_.run_lanes(2, [&](int lane) {
      policy_.forward_network(lane, mb_obs_.data(), M);
      if (lane == 0) {
        pb.mean = policy_.mean();
        lp = policy_loss(pb, def_.loss, work_, dmean_.data(), policy_.log_std_grad(), &ps);
        guide(pb.mean);
        policy_.backward_network(0, mb_obs_.data(), M, dmean_.data());
        sq[0] = sum_squares(g, policy_.network_begin(0), policy_.network_end(0)) +
                sum_squares(g, ls, end);
      } else {
        lv = value_loss(M, policy_.values(), mb_val_.data(), mb_ret_.data(), def_.value_loss,
                        clip_v, def_.vf_coef, dvalue_.data());
        int_value_loss();
        policy_.backward_network(1, mb_obs_.data(), M, dvalue_.data(), dint);
        sq[1] = sum_squares(g, policy_.network_begin(1), policy_.network_end(1));
      }
    });
    norm = std::sqrt(sq[0] + sq[1]);
  } else {
    policy_.forward(mb_obs_.data(), M, true, true, rnd_ != nullptr);
    pb.mean = policy_.mean();
    lp = policy_loss(pb, def_.loss, work_, dmean_.data(), policy_.log_std_grad(), &ps);
    guide(pb.mean);
    lv = value_loss(M, policy_.values(), mb_val_.data(), mb_ret_.data(), def_.value_loss, clip_v,
                    def_.vf_coef, dvalue_.data());
    int_value_loss();
    policy_.backward(mb_obs_.data(), M, dmean_.data(), dvalue_.data(), dint);
    norm = global_norm();
  }
  if (comm_->size() > 1) {
    // Data-parallel: the mean over the ranks is the whole minibatch's gradient; the clip and the
    // step then see the same bits on every rank.
    average_gradients();
    norm = global_norm();
  }
  if (iteration_ < def_.critic_warmup) {
    // Critic warm-up: every gradient outside the critic is dropped before the norm and the step.
    std::vector<float>& g = policy_.grads();
    size_t from = 0;
    for (const auto& [b, e] : critic_ranges_) {
      std::fill(g.begin() + from, g.begin() + b, 0.0f);
      from = e;
    }
    std::fill(g.begin() + from, g.end(), 0.0f);
    norm = global_norm();
  }
  adam_step(clip_factor(norm, def_.max_grad_norm));
  if (rnd_) {
    // The predictor has its own parameters and Adam, outside PPO's norm clip.
    acc.rnd.predictor_loss += rnd_->train_step(idx, M, &acc.rnd.predictor_share);
    acc.rnd.int_value_loss += lvi;
  }

  acc.policy_loss += ps.loss;
  acc.value_loss += lv;
  acc.entropy += ps.entropy;
  acc.total_loss += lp + def_.vf_coef * lv;
  if (rnd_) acc.total_loss += def_.vf_coef * lvi;
  acc.approx_kl += ps.approx_kl;
  acc.clip_frac += ps.clip_frac;
  acc.grad_norm += norm;
  acc.demo_rho_mean += ps.demo_rho_mean;
  acc.demo_rho_max = std::max(acc.demo_rho_max, ps.demo_rho_max);
  acc.demo_clipped += ps.demo_clipped;
  acc.demo_ess += ps.demo_ess;
  acc.demo_logp += ps.demo_logp;
  acc.demo_z += ps.z;
  const double denom = std::abs(ps.agent_part) + std::abs(ps.demo_part);
  acc.demo_loss_share += denom > 0 ? std::abs(ps.demo_part) / denom : 0.0;
  acc.ratio_limited += ps.ratio_limited;
  ++acc.minibatch_steps;
  kl_epoch += ps.approx_kl;
}

bool Ppo::needs_expert_labels() const {
  return def_.guide_coef > 0 && def_.guide_on == GuideOn::all;
}

double Ppo::guide_weight() const {
  if (def_.guide_coef <= 0) return 0.0;
  return def_.guide_coef * std::pow(def_.guide_decay, static_cast<double>(iteration_));
}

void Ppo::add_guide(const float* mean, int M, double weight, float* dmean, float* dlog_std,
                    PpoStats& acc, int gm) {
  // L_guide = w / M * sum over labelled rows of the BC loss: bc_loss averages over its gm rows,
  // so its value and gradients are scaled by w * gm / M.
  const int A = policy_.act_dim();
  for (int r = 0; r < gm; ++r)
    std::memcpy(&g_mean_[size_t(r) * A], mean + size_t(g_rows_[r]) * A, sizeof(float) * A);
  const double loss = bc_loss(gm, A, g_mean_.data(), policy_.log_std(), g_act_.data(),
                              def_.guide_loss, g_dmean_.data(), g_dls_.data());
  const double scale = weight * gm / M;
  for (int r = 0; r < gm; ++r)
    for (int k = 0; k < A; ++k)
      dmean[size_t(g_rows_[r]) * A + k] += static_cast<float>(scale * g_dmean_[size_t(r) * A + k]);
  for (int k = 0; k < A; ++k) dlog_std[k] += static_cast<float>(scale * g_dls_[k]);
  acc.guide_loss += loss;
  acc.guide_share += double(gm) / M;
}

double Ppo::global_norm() {
  const float* g = policy_.grads().data();
  const size_t n = policy_.grads().size(), nb = partial_.size();
  auto blocks = [&](int begin, int end) {
    for (int k = begin; k < end; ++k)
      partial_[k] = sum_squares(g, size_t(k) * kParamBlock, std::min(n, (k + 1) * kParamBlock));
  };
  if (pool_ && pool_->size() > 1 && nb > 1) {
    pool_->parallel_for(static_cast<int>(nb), 1, [&](int, int b, int e) { blocks(b, e); });
  } else {
    blocks(0, static_cast<int>(nb));
  }
  double s = 0;
  for (double p : partial_) s += p;
  return std::sqrt(s);
}

void Ppo::adam_step(double factor) {
  AdamDef ad;
  ad.lr = def_.lr;
  ad.eps = def_.adam_eps;
  adam_.begin_step(ad);
  float* theta = policy_.params().data();
  const float* g = policy_.grads().data();
  const size_t n = policy_.params().size(), nb = partial_.size();
  auto blocks = [&](int begin, int end) {
    for (int k = begin; k < end; ++k)
      adam_.update(theta, g, factor, size_t(k) * kParamBlock, std::min(n, (k + 1) * kParamBlock));
  };
  if (pool_ && pool_->size() > 1 && nb > 1) {
    pool_->parallel_for(static_cast<int>(nb), 1, [&](int, int b, int e) { blocks(b, e); });
  } else {
    blocks(0, static_cast<int>(nb));
  }
}

std::vector<uint8_t> Ppo::save(const std::map<std::string, std::vector<uint8_t>>& extras) const {
  ByteWriter w;
  w.put<uint32_t>(kPpoMagic);
  w.put<uint32_t>(kPpoVersion);
  encode_ppo_def(w, def_);  // always the newest version's layout
  w.put<int32_t>(n_envs_);
  w.put_vector(policy_.params());
  w.put_vector(adam_.m());
  w.put_vector(adam_.v());
  w.put<int64_t>(adam_.steps());
  policy_.obs_normalizer().save(w);
  reward_norm_.save(w);
  w.put<Rng>(rng_);
  w.put<int64_t>(iteration_);
  // RND's state is one more extra, so the layout (and a checkpoint without RND) is unchanged.
  std::map<std::string, std::vector<uint8_t>> all = extras;
  if (rnd_ && !all.emplace(kRndExtra, rnd_->save()).second)
    throw std::logic_error(std::string("checkpoint extra '") + kRndExtra + "' is PPO's own");
  w.put<uint64_t>(all.size());
  for (const auto& [k, v] : all) {
    w.put_string(k);
    w.put_vector(v);
  }
  return seal(w.bytes());
}

std::unique_ptr<Ppo> Ppo::load(const std::vector<uint8_t>& bytes, ThreadPool* pool,
                               std::map<std::string, std::vector<uint8_t>>* extras) {
  const Unsealed u = unseal(bytes.data(), bytes.size(), "PPO checkpoint");
  ByteReader r(u.data, u.size, "PPO checkpoint");
  if (r.get<uint32_t>() != kPpoMagic) throw std::runtime_error("not a taskphase PPO checkpoint");
  const uint32_t version = r.get<uint32_t>();
  if (version < 1 || version > kPpoVersion)
    throw std::runtime_error("PPO checkpoint version " + std::to_string(version) +
                             " is not supported (expected " + std::to_string(kPpoVersion) + ")");
  const PpoDef def = version >= 4 ? decode_ppo_def(r) : decode_ppo_def_v1_to_v3(r, version);
  if (version < 4) {  // the record reader checks its own; legacy layouts are checked here
    check_field_ranges(def.net, "PPO checkpoint: network");
    check_field_ranges(def.loss, "PPO checkpoint: loss");
    check_field_ranges(def, "PPO checkpoint");
  }
  const int n_envs = r.get<int32_t>();
  // Sizes are checked before anything is allocated from them: a damaged file must be refused,
  // not turned into a multi-gigabyte allocation.
  // The reward normaliser stores one return per instance, so a true count fits in the bytes left.
  if (n_envs < 1 || n_envs > (1 << 24) || size_t(n_envs) > r.left() / sizeof(double))
    throw std::runtime_error(
        "PPO checkpoint: instance count " + std::to_string(n_envs) +
        " is out of range [1, 16777216] or larger than the file (damaged file?)");
  {
    // Every layer of the actor, its output included (the critic's are as many again at least):
    // the parameters, then Adam's two moments, follow in the file, so a true network fits thrice.
    size_t params = 0, prev = static_cast<size_t>(def.net.obs_dim);
    for (int h : def.net.hidden) params += (prev + 1) * static_cast<size_t>(h), prev = size_t(h);
    params += (prev + 1) * static_cast<size_t>(std::max(def.net.act_dim, 0));
    if (def.net.obs_dim < 1 || def.net.act_dim < 1 || def.net.hidden.empty() ||
        params > r.left() / (3 * sizeof(float)))
      throw std::runtime_error(
          "PPO checkpoint: its network is larger than the parameters it holds (damaged file?)");
  }
  // Everything is read before the learner is built: whether it has RND (and so an intrinsic
  // head) is known only from the extras at the end.
  auto params = r.get_vector<float>();
  auto m = r.get_vector<float>();
  auto v = r.get_vector<float>();
  const int64_t adam_steps = r.get<int64_t>();
  ObsNormalizer obs_norm(def.net.obs_dim, def.net.normalize_obs, def.net.obs_clip);
  obs_norm.load(r);
  RewardNormalizer reward_norm(n_envs, def.gamma, def.normalize_reward, def.reward_clip);
  reward_norm.load(r);
  const Rng rng = r.get<Rng>();
  const int64_t iteration = r.get<int64_t>();
  std::map<std::string, std::vector<uint8_t>> all;
  const uint64_t ne = r.get<uint64_t>();
  for (uint64_t k = 0; k < ne; ++k) {
    std::string key = r.get_string();
    all[key] = r.get_vector<uint8_t>();
  }
  r.expect_done();
  std::unique_ptr<Rnd> rnd;
  PpoDef full = def;
  if (const auto it = all.find(kRndExtra); it != all.end()) {
    rnd = Rnd::load(it->second);
    full.rnd = rnd->def();
    all.erase(it);
  }
  auto ppo = std::make_unique<Ppo>(full, n_envs, pool);
  if (params.size() != ppo->policy_.params().size() || m.size() != params.size() ||
      v.size() != params.size())
    throw std::runtime_error("PPO checkpoint: parameter count does not match its network");
  if (rnd && (rnd->def().obs_dim != def.net.obs_dim || rnd->def().n_envs != n_envs))
    throw std::runtime_error("PPO checkpoint: its RND state is for other sizes than its network");
  ppo->policy_.params() = std::move(params);
  ppo->adam_.m() = std::move(m);
  ppo->adam_.v() = std::move(v);
  ppo->adam_.set_steps(adam_steps);
  ppo->policy_.obs_normalizer() = obs_norm;
  ppo->reward_norm_ = reward_norm;
  ppo->rng_ = rng;
  ppo->iteration_ = iteration;
  if (rnd) ppo->rnd_ = std::move(rnd);
  if (extras)
    for (auto& [k, val] : all) (*extras)[k] = std::move(val);
  return ppo;
}

void Ppo::save_file(const std::string& path,
                    const std::map<std::string, std::vector<uint8_t>>& extras) const {
  const auto bytes = save(extras);
  const std::string tmp = path + ".tmp";
  {
    std::ofstream f(tmp, std::ios::binary | std::ios::trunc);
    if (!f) throw std::runtime_error("cannot write checkpoint '" + path + "'");
    f.write(reinterpret_cast<const char*>(bytes.data()), std::streamsize(bytes.size()));
    if (!f) throw std::runtime_error("writing checkpoint '" + path + "' failed");
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0)
    throw std::runtime_error("cannot move checkpoint into place at '" + path + "'");
}

std::vector<uint8_t> Ppo::read_file(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot open checkpoint '" + path + "'");
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), {});
}

}  // namespace tp
