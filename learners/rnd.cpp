// Random network distillation: intrinsic rewards from a predictor chasing a fixed random network.
#include "learners/rnd.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <string>

#include "core/bytes.h"
#include "learners/actor_critic.h"

namespace tp {
namespace {

constexpr const char* kMagic = "taskphase-rnd-1";

std::vector<float> plain(const RndVector<float>& v) {
  return std::vector<float>(v.begin(), v.end());
}

void assign(RndVector<float>& dst, const std::vector<float>& src, const char* what) {
  if (src.size() != dst.size())
    throw std::runtime_error(std::string("RND state: ") + what + " has " +
                             std::to_string(src.size()) + " values, its network " +
                             std::to_string(dst.size()));
  std::copy(src.begin(), src.end(), dst.begin());
}

// Orthogonal weights with gain sqrt(2) on every layer, the output one included, and zero
// biases: the reference's init_scale for both networks.
void init_network(const MlpShape& s, float* p, uint64_t seed) {
  for (int l = 0; l < s.layers(); ++l) {
    const int no = s.layer_out(l), ni = s.layer_in(l);
    std::vector<double> w(size_t(no) * ni);
    orthogonal_init(no, ni, std::sqrt(2.0), derive_seed(seed, l), w.data());
    for (size_t k = 0; k < w.size(); ++k) p[s.weight_offset(l) + k] = static_cast<float>(w[k]);
    std::fill(p + s.bias_offset(l), p + s.bias_offset(l) + no, 0.0f);
  }
}

}  // namespace

void read_rnd_def(const Config& c, RndDef& d) {
  // Under their full names (rnd.KEY), so errors and the list of known keys say where they live.
  visit_fields(d, [&](const char*, const char* key, auto& v, auto lo, auto hi) {
    if constexpr (requires { read_field(c, key, v, lo, hi); })
      if (key) read_field(c, (std::string("rnd.") + key).c_str(), v, lo, hi);
  });
}

void intrinsic_gae(int T, int N, const float* rewards, const float* values,
                   const float* last_values, double gamma, double lam, float* advantages,
                   float* returns) {
  for (int i = 0; i < N; ++i) {
    double next_adv = 0.0;
    for (int t = T - 1; t >= 0; --t) {
      const size_t k = size_t(t) * N + i;
      const double next_v = t + 1 < T ? double(values[k + N]) : double(last_values[i]);
      const double adv =
          double(rewards[k]) + gamma * next_v - double(values[k]) + gamma * lam * next_adv;
      advantages[k] = static_cast<float>(adv);
      returns[k] = static_cast<float>(adv + double(values[k]));
      next_adv = adv;
    }
  }
}

void IntrinsicRewardNormalizer::apply(int T, int N, const float* rewards, float* out) {
  if (N != static_cast<int>(ret_.size()))
    throw std::invalid_argument("intrinsic reward normaliser was made for " +
                                std::to_string(ret_.size()) + " instances, the rollout has " +
                                std::to_string(N));
  batch_.resize(size_t(T) * N);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i) {
      const size_t k = size_t(t) * N + i;
      ret_[i] = ret_[i] * gamma_ + double(rewards[k]);
      batch_[k] = ret_[i];
    }
  rms_.update(batch_.data(), T * N);
  const double inv = 1.0 / std::sqrt(rms_.var()[0] + 1e-8);
  for (size_t k = 0; k < batch_.size(); ++k) out[k] = static_cast<float>(double(rewards[k]) * inv);
}

void IntrinsicRewardNormalizer::save(ByteWriter& w) const {
  w.put<double>(gamma_);
  w.put_vector(ret_);
  rms_.save(w);
}

void IntrinsicRewardNormalizer::load(ByteReader& r) {
  const double gamma = r.get<double>();
  auto ret = r.get_vector<double>();
  if (ret.size() != ret_.size())
    throw std::runtime_error("intrinsic reward normaliser state is for " +
                             std::to_string(ret.size()) + " instances, this learner has " +
                             std::to_string(ret_.size()));
  gamma_ = gamma;
  ret_ = std::move(ret);
  rms_.load(r);
}

Rnd::Rnd(const RndDef& def)
    : def_(def),
      target_(shape(), def_.precision),
      predictor_(shape(), def_.precision),
      obs_norm_(def.obs_dim, true, def.obs_clip),
      int_norm_(def.n_envs, def.int_gamma),
      rng_(Rng::stream(def.seed, 0x524E44, 0x4D41534B)) {  // "RND", "MASK"
  if (def.obs_dim < 1) throw std::invalid_argument("RND needs obs_dim >= 1");
  if (def.n_envs < 1) throw std::invalid_argument("RND needs at least one instance");
  if (def.hidden.empty())
    throw std::invalid_argument("config key 'rnd.hidden' must list >= 1 layer");
  for (int h : def.hidden)
    if (h < 1 || h > 4096)
      throw std::invalid_argument("config key 'rnd.hidden': layer width " + std::to_string(h) +
                                  " is out of range; allowed [1, 4096]");
  const size_t n = shape().param_count();
  target_params_.assign(n, 0.0f);
  predictor_params_.assign(n, 0.0f);
  grads_.assign(n, 0.0f);
  adam_ = Adam<float>(n);
  // Two independent draws: a predictor that started equal to the target would give no reward.
  init_network(shape(), target_params_.data(), derive_seed(def.seed, 0x544752));     // "TGR"
  init_network(shape(), predictor_params_.data(), derive_seed(def.seed, 0x505244));  // "PRD"
}

MlpShape Rnd::shape() const {
  return MlpShape{def_.obs_dim, def_.hidden, def_.features, def_.activation, false};
}

void Rnd::seed_observations(const float* rows, int n) {
  obs_norm_.update(rows, n, n);
}

void Rnd::features(const float* x, int n) {
  target_.forward(target_params_.data(), x, n);
  predictor_.forward(predictor_params_.data(), x, n);
}

void Rnd::errors(const float* rows, int n, float* out) {
  const int od = def_.obs_dim, F = def_.features;
  mb_x_.resize(size_t(n) * od);
  obs_norm_.normalize(rows, n, mb_x_.data());
  features(mb_x_.data(), n);
  const float* t = target_.output();
  const float* p = predictor_.output();
  for (int j = 0; j < n; ++j) {
    double e = 0;
    for (int f = 0; f < F; ++f) {
      const double d = double(p[size_t(j) * F + f]) - double(t[size_t(j) * F + f]);
      e += d * d;
    }
    out[j] = static_cast<float>(e / F);
  }
}

void Rnd::prepare(const Rollout& ro, float* r_int) {
  const int T = ro.T, N = ro.N, od = ro.obs_dim, B = T * N, F = def_.features;
  if (od != def_.obs_dim || N != def_.n_envs)
    throw std::invalid_argument("RND was made for obs " + std::to_string(def_.obs_dim) + " and " +
                                std::to_string(def_.n_envs) + " instances, the rollout has " +
                                std::to_string(od) + " and " + std::to_string(N));
  // The observation each step led to: the true final one where an episode ended.
  raw_.resize(size_t(B) * od);
  for (int t = 0; t < T; ++t)
    for (int i = 0; i < N; ++i)
      std::memcpy(&raw_[(size_t(t) * N + i) * od], ro.next_obs(t, i), sizeof(float) * od);
  std::vector<float> err(B);
  errors(raw_.data(), B, err.data());
  double se = 0;
  for (float e : err) se += e;
  int_norm_.apply(T, N, err.data(), r_int);
  double s = 0, ss = 0, mx = B > 0 ? double(r_int[0]) : 0.0;
  for (int k = 0; k < B; ++k) {
    s += r_int[k];
    mx = std::max(mx, double(r_int[k]));
  }
  const double mean = B > 0 ? s / B : 0.0;
  for (int k = 0; k < B; ++k) ss += (double(r_int[k]) - mean) * (double(r_int[k]) - mean);
  stats_ = RndStats{};
  stats_.int_error_mean = B > 0 ? se / B : 0.0;
  stats_.int_reward_mean = mean;
  stats_.int_reward_std = B > 0 ? std::sqrt(ss / B) : 0.0;
  stats_.int_reward_max = mx;
  stats_.int_return_std = std::sqrt(int_norm_.var());

  obs_norm_.update(ro.obs.data(), B, B);
  // Training rows with the updated statistics, and their (fixed) target features.
  rows_.resize(size_t(B) * od);
  obs_norm_.normalize(raw_.data(), B, rows_.data());
  target_.forward(target_params_.data(), rows_.data(), B);
  target_feat_.assign(target_.output(), target_.output() + size_t(B) * F);
}

double Rnd::train_step(const int* idx, int M, double* share) {
  const int od = def_.obs_dim, F = def_.features;
  mb_x_.resize(size_t(M) * od);
  mb_t_.resize(size_t(M) * F);
  int kept = 0;
  for (int j = 0; j < M; ++j) {
    if (!(rng_.uniform() < def_.proportion)) continue;
    const size_t k = size_t(idx[j]);
    if ((k + 1) * od > rows_.size())
      throw std::logic_error("Rnd::train_step: row outside the prepared rollout");
    std::memcpy(&mb_x_[size_t(kept) * od], &rows_[k * od], sizeof(float) * od);
    std::memcpy(&mb_t_[size_t(kept) * F], &target_feat_[k * F], sizeof(float) * F);
    ++kept;
  }
  if (share) *share += M > 0 ? double(kept) / M : 0.0;
  if (kept == 0) return 0.0;
  predictor_.forward(predictor_params_.data(), mb_x_.data(), kept);
  const float* p = predictor_.output();
  dout_.resize(size_t(kept) * F);
  // Loss: mean over the kept rows of the mean squared feature error.
  const double scale = 1.0 / (double(F) * kept);
  double loss = 0;
  for (size_t q = 0; q < size_t(kept) * F; ++q) {
    const double d = double(p[q]) - double(mb_t_[q]);
    loss += d * d;
    dout_[q] = static_cast<float>(2.0 * d * scale);
  }
  predictor_.backward(predictor_params_.data(), grads_.data(), mb_x_.data(), kept, dout_.data(),
                      nullptr);
  AdamDef ad;
  ad.lr = def_.lr;
  ad.eps = def_.adam_eps;
  adam_.step(predictor_params_.data(), grads_.data(), 1.0, ad);
  return loss * scale;
}

std::vector<uint8_t> Rnd::save() const {
  ByteWriter w;
  w.put_string(kMagic);
  write_field_record(w, def_);
  w.put_vector(plain(target_params_));
  w.put_vector(plain(predictor_params_));
  w.put_vector(adam_.m());
  w.put_vector(adam_.v());
  w.put<int64_t>(adam_.steps());
  obs_norm_.save(w);
  int_norm_.save(w);
  w.put<Rng>(rng_);
  w.put<uint8_t>(seeded_ ? 1 : 0);
  return w.take();
}

namespace {

RndDef read_header(ByteReader& r) {
  const std::string m = r.get_string();
  if (m != kMagic)
    throw std::runtime_error("not an RND state (header '" + m + "'; this build reads " + kMagic +
                             ")");
  RndDef d;
  read_field_record(r, d, "RND state");
  d.on = true;
  return d;
}

}  // namespace

RndDef Rnd::peek_def(const std::vector<uint8_t>& bytes) {
  ByteReader r(bytes, "RND state");
  return read_header(r);
}

std::unique_ptr<Rnd> Rnd::load(const std::vector<uint8_t>& bytes) {
  ByteReader r(bytes, "RND state");
  const RndDef d = read_header(r);
  {
    // Refuse a damaged size before allocating from it.
    MlpShape s{d.obs_dim, d.hidden, d.features, d.activation, false};
    if (d.obs_dim < 1 || d.features < 1 || d.n_envs < 1 || d.n_envs > (1 << 24) ||
        s.param_count() > r.left() / sizeof(float))
      throw std::runtime_error("RND state: its networks are larger than the bytes it holds");
  }
  auto rnd = std::make_unique<Rnd>(d);
  assign(rnd->target_params_, r.get_vector<float>(), "target");
  assign(rnd->predictor_params_, r.get_vector<float>(), "predictor");
  auto m = r.get_vector<float>();
  auto v = r.get_vector<float>();
  if (m.size() != rnd->adam_.size() || v.size() != rnd->adam_.size())
    throw std::runtime_error("RND state: Adam moments do not match the predictor");
  rnd->adam_.m() = std::move(m);
  rnd->adam_.v() = std::move(v);
  rnd->adam_.set_steps(r.get<int64_t>());
  rnd->obs_norm_.load(r);
  rnd->int_norm_.load(r);
  rnd->rng_ = r.get<Rng>();
  rnd->seeded_ = r.get<uint8_t>() != 0;
  r.expect_done();
  return rnd;
}

}  // namespace tp
