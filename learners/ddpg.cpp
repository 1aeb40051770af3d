// DDPG/TD3 updates: TD targets from the target networks, the critics' mean-squared step, and the
// actor's step through the first critic's action gradient with the demonstration terms.
#include "learners/ddpg.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tp {
namespace {

constexpr uint32_t kDdpgMagic = 0x44445047;  // "DDPG"
constexpr uint32_t kDdpgVersion = 1;

// PyTorch's nn.Linear default: weights and biases uniform in +-1/sqrt(fan_in) (what CleanRL and
// SB3 train their DDPG/TD3 networks from).
void init_linear_default(const MlpShape& shape, float* p, uint64_t seed, uint64_t net) {
  for (int l = 0; l < shape.layers(); ++l) {
    const int ni = shape.layer_in(l), no = shape.layer_out(l);
    const double bound = 1.0 / std::sqrt(double(ni));
    Rng rng = Rng::stream(seed, net, uint64_t(l));
    float* w = p + shape.weight_offset(l);
    for (int k = 0; k < no * ni; ++k) w[k] = float(rng.uniform(-bound, bound));
    float* b = p + shape.bias_offset(l);
    for (int k = 0; k < no; ++k) b[k] = float(rng.uniform(-bound, bound));
  }
}

void polyak_step(std::vector<float>& target, const std::vector<float>& online, double polyak) {
  const float a = float(polyak), b = float(1.0 - polyak);
  for (size_t i = 0; i < target.size(); ++i) target[i] = a * target[i] + b * online[i];
}

// x (obs_dim + act_dim) x n: each column an observation followed by its action.
void join(const float* obs, int od, const float* act, int ad, int n, std::vector<float>& x) {
  x.resize(size_t(n) * (od + ad));
  for (int j = 0; j < n; ++j) {
    float* col = &x[size_t(j) * (od + ad)];
    std::copy(obs + size_t(j) * od, obs + size_t(j + 1) * od, col);
    std::copy(act + size_t(j) * ad, act + size_t(j + 1) * ad, col + od);
  }
}

double mean(const std::vector<float>& v, int n) {
  double s = 0;
  for (int j = 0; j < n; ++j) s += v[size_t(j)];
  return n > 0 ? s / n : 0.0;
}

}  // namespace

void read_ddpg_def(const Config& c, DdpgDef& d) {
  read_config_fields(c, d);
  if (!(d.target_low < d.target_high))
    throw ConfigError("config keys 'target_low' = " + std::to_string(d.target_low) +
                      " and 'target_high' = " + std::to_string(d.target_high) +
                      ": the low bound must be below the high one");
}

Ddpg::Ddpg(const DdpgDef& def) : def_(def) {
  if (def_.obs_dim < 1 || def_.act_dim < 1)
    throw std::invalid_argument("DDPG: observation and action sizes must be positive");
  MlpShape a{def_.obs_dim, def_.hidden, def_.act_dim, def_.activation, false};
  MlpShape q{def_.obs_dim + def_.act_dim, def_.hidden, 1, def_.activation, false};
  actor_net_ = Mlp<float>(a, def_.precision);
  critic_net_ = Mlp<float>(q, def_.precision);
  actor_.assign(a.param_count(), 0.0f);
  init_linear_default(a, actor_.data(), def_.seed, 0);
  actor_t_ = actor_;
  actor_grad_.assign(actor_.size(), 0.0f);
  actor_adam_ = Adam<float>(actor_.size());
  for (int k = 0; k < critics(); ++k) {
    critic_[k].assign(q.param_count(), 0.0f);
    init_linear_default(q, critic_[k].data(), def_.seed, 1 + uint64_t(k));
    critic_t_[k] = critic_[k];
    critic_adam_[k] = Adam<float>(critic_[k].size());
  }
  critic_grad_.assign(q.param_count(), 0.0f);
  obs_norm_ = ObsNormalizer(def_.obs_dim, def_.normalize_obs, def_.obs_clip);
  noise_rng_ = Rng::stream(def_.seed, 0x544e, 0);
}

void Ddpg::normalize(const std::vector<float>& raw, int n, std::vector<float>& out) const {
  out.resize(size_t(n) * def_.obs_dim);
  obs_norm_.normalize(raw.data(), n, out.data());
}

void Ddpg::actor_forward(const std::vector<float>& params, const float* obs_n, int n, float* out) {
  actor_net_.forward(params.data(), obs_n, n);
  const float* u = actor_net_.output();
  for (size_t k = 0; k < size_t(n) * def_.act_dim; ++k) out[k] = std::tanh(u[k]);
}

void Ddpg::act(const float* obs, int n, float* action) {
  std::vector<float> on(size_t(n) * def_.obs_dim);
  obs_norm_.normalize(obs, n, on.data());
  actor_forward(actor_, on.data(), n, action);
}

void Ddpg::q_value(const float* obs, const float* action, int n, float* q) {
  std::vector<float> on(size_t(n) * def_.obs_dim), x;
  obs_norm_.normalize(obs, n, on.data());
  join(on.data(), def_.obs_dim, action, def_.act_dim, n, x);
  critic_net_.forward(critic_[0].data(), x.data(), n);
  std::copy(critic_net_.output(), critic_net_.output() + n, q);
}

void Ddpg::update_targets() {
  polyak_step(actor_t_, actor_, def_.polyak);
  for (int k = 0; k < critics(); ++k) polyak_step(critic_t_[k], critic_[k], def_.polyak);
}

void Ddpg::check_batch(const DdpgBatch& b) const {
  const int B = b.B, od = def_.obs_dim, ad = def_.act_dim;
  if (B < 1 || b.demo < 0 || b.demo > B || b.obs.size() != size_t(B) * od ||
      b.next_obs.size() != size_t(B) * od || b.act.size() != size_t(B) * ad ||
      b.reward.size() != size_t(B) || b.terminal.size() != size_t(B))
    throw std::invalid_argument("DDPG update: the batch's arrays do not match its size");
}

void Ddpg::prepare(const DdpgBatch& b) {
  const int B = b.B, od = def_.obs_dim, ad = def_.act_dim;
  check_batch(b);
  normalize(b.obs, B, obs_n_);
  normalize(b.next_obs, B, next_n_);
  // y = r + gamma (1 - terminal) min_k Q'_k(s', pi'(s') + clipped noise).
  a_next_.resize(size_t(B) * ad);
  actor_forward(actor_t_, next_n_.data(), B, a_next_.data());
  if (def_.target_noise > 0) {
    const double c = def_.target_noise_clip;
    for (float& a : a_next_) {
      const double e = std::clamp(def_.target_noise * noise_rng_.normal(), -c, c);
      a = float(std::clamp(double(a) + e, -1.0, 1.0));
    }
  }
  join(next_n_.data(), od, a_next_.data(), ad, B, x_);
  q_next_.assign(size_t(B), 0.0f);
  for (int k = 0; k < critics(); ++k) {
    critic_net_.forward(critic_t_[k].data(), x_.data(), B);
    const float* q = critic_net_.output();
    for (int j = 0; j < B; ++j)
      q_next_[size_t(j)] = k == 0 ? q[j] : std::min(q_next_[size_t(j)], q[j]);
  }
  y_.resize(size_t(B));
  for (int j = 0; j < B; ++j) {
    double y = double(b.reward[size_t(j)]) +
               (b.terminal[size_t(j)] ? 0.0 : def_.gamma * double(q_next_[size_t(j)]));
    y = std::clamp(y, def_.target_low, def_.target_high);
    y_[size_t(j)] = float(y);
  }
}

double Ddpg::critic_pass(const DdpgBatch& b, int k, float* grad) {
  const int B = b.B;
  join(obs_n_.data(), def_.obs_dim, b.act.data(), def_.act_dim, B, x_);
  critic_net_.forward(critic_[k].data(), x_.data(), B);
  const float* q = critic_net_.output();
  dq_.resize(size_t(B));
  q_.resize(size_t(B));
  double loss = 0;
  for (int j = 0; j < B; ++j) {
    const double e = double(q[j]) - double(y_[size_t(j)]);
    loss += e * e;
    dq_[size_t(j)] = float(2.0 * e / B);
    q_[size_t(j)] = q[j];
  }
  if (grad) critic_net_.backward(critic_[k].data(), grad, x_.data(), B, dq_.data(), nullptr);
  return loss / B;
}

double Ddpg::actor_pass(const DdpgBatch& b, float* grad, DdpgStats& st) {
  const int B = b.B, od = def_.obs_dim, ad = def_.act_dim, D = b.demo;
  // The Q-filter's Q(s, a_demo), by the same critic the actor is trained through.
  std::vector<float> q_demo(static_cast<size_t>(D));
  if (D > 0 && def_.bc_coef > 0 && def_.q_filter) {
    const size_t first = size_t(B - D);
    join(obs_n_.data() + first * od, od, b.act.data() + first * ad, ad, D, x_);
    critic_net_.forward(critic_[0].data(), x_.data(), D);
    std::copy(critic_net_.output(), critic_net_.output() + D, q_demo.begin());
  }
  a_pi_.resize(size_t(B) * ad);
  actor_forward(actor_, obs_n_.data(), B, a_pi_.data());
  join(obs_n_.data(), od, a_pi_.data(), ad, B, x_);
  critic_net_.forward(critic_[0].data(), x_.data(), B);
  const std::vector<float> q_pi(critic_net_.output(), critic_net_.output() + B);
  dq_.assign(size_t(B), float(-def_.q_coef / B));
  dx_.resize(size_t(B) * (od + ad));
  critic_grad_.resize(critic_[0].size());
  critic_net_.backward(critic_[0].data(), critic_grad_.data(), x_.data(), B, dq_.data(),
                       dx_.data());
  da_.resize(size_t(B) * ad);
  double sq = 0, bc = 0;
  int kept = 0;
  const double l2 = def_.q_coef * def_.action_l2 * 2.0 / (double(B) * ad);
  for (int j = 0; j < B; ++j) {
    const int d = j - (B - D);  // demonstration row index, or negative
    const bool keep =
        d >= 0 && def_.bc_coef > 0 && (!def_.q_filter || q_demo[size_t(d)] > q_pi[size_t(j)]);
    kept += keep ? 1 : 0;
    for (int k = 0; k < ad; ++k) {
      const size_t i = size_t(j) * ad + k;
      const double a = a_pi_[i];
      double g = dx_[size_t(j) * (od + ad) + od + k] + l2 * a;
      sq += a * a;
      if (keep) {
        const double e = a - double(b.act[i]);
        bc += e * e;
        g += def_.bc_coef * 2.0 * e;
      }
      da_[i] = float(g * (1.0 - a * a));  // through tanh
    }
  }
  st.q_pi_mean = mean(q_pi, B);
  st.bc_loss = bc;
  st.q_filter_share = D > 0 ? double(kept) / D : 0.0;
  // actor_net_ still holds its forward pass on obs_n_ (the critic has its own buffers).
  if (grad) actor_net_.backward(actor_.data(), grad, obs_n_.data(), B, da_.data(), nullptr);
  return def_.q_coef * (-st.q_pi_mean + def_.action_l2 * sq / (double(B) * ad)) + def_.bc_coef * bc;
}

double Ddpg::critic_loss_grad(const DdpgBatch& b, int k, std::vector<float>* grad) {
  if (k < 0 || k >= critics()) throw std::out_of_range("DDPG: no critic " + std::to_string(k));
  prepare(b);
  if (grad) grad->assign(critic_[k].size(), 0.0f);
  return critic_pass(b, k, grad ? grad->data() : nullptr);
}

double Ddpg::actor_loss_grad(const DdpgBatch& b, std::vector<float>* grad) {
  check_batch(b);
  normalize(b.obs, b.B, obs_n_);
  if (grad) grad->assign(actor_.size(), 0.0f);
  DdpgStats st;
  return actor_pass(b, grad ? grad->data() : nullptr, st);
}

DdpgStats Ddpg::update(const DdpgBatch& b, bool sync_targets) {
  DdpgStats st;
  prepare(b);
  st.target_mean = mean(y_, b.B);
  AdamDef cdef;
  cdef.lr = def_.critic_lr;
  cdef.eps = def_.adam_eps;
  double gn = 0;
  for (int k = 0; k < critics(); ++k) {
    critic_grad_.resize(critic_[k].size());
    st.critic_loss += critic_pass(b, k, critic_grad_.data());
    if (k == 0) st.q_mean = mean(q_, b.B);
    gn += sum_squares(critic_grad_.data(), 0, critic_grad_.size());
    critic_adam_[k].step(critic_[k].data(), critic_grad_.data(), 1.0, cdef);
  }
  st.critic_grad_norm = std::sqrt(gn);
  ++updates_;
  if (updates_ % def_.policy_delay == 0) {
    st.actor_loss = actor_pass(b, actor_grad_.data(), st);
    st.actor_grad_norm = std::sqrt(sum_squares(actor_grad_.data(), 0, actor_grad_.size()));
    AdamDef adef;
    adef.lr = def_.actor_lr;
    adef.eps = def_.adam_eps;
    actor_adam_.step(actor_.data(), actor_grad_.data(), 1.0, adef);
    ++actor_updates_;
    if (sync_targets) update_targets();
  }
  st.actor_updates = actor_updates_;
  return st;
}

void Ddpg::save(ByteWriter& w) const {
  w.put<uint32_t>(kDdpgMagic);
  w.put<uint32_t>(kDdpgVersion);
  write_field_record(w, def_);
  w.put_vector(actor_);
  w.put_vector(actor_t_);
  w.put_vector(actor_adam_.m());
  w.put_vector(actor_adam_.v());
  w.put<int64_t>(actor_adam_.steps());
  for (int k = 0; k < critics(); ++k) {
    w.put_vector(critic_[k]);
    w.put_vector(critic_t_[k]);
    w.put_vector(critic_adam_[k].m());
    w.put_vector(critic_adam_[k].v());
    w.put<int64_t>(critic_adam_[k].steps());
  }
  obs_norm_.save(w);
  w.put<Rng>(noise_rng_);
  w.put<int64_t>(updates_);
  w.put<int64_t>(actor_updates_);
}

std::unique_ptr<Ddpg> Ddpg::load(ByteReader& r) {
  if (r.get<uint32_t>() != kDdpgMagic) throw std::runtime_error("not a taskphase DDPG state");
  const uint32_t version = r.get<uint32_t>();
  if (version != kDdpgVersion)
    throw std::runtime_error("DDPG state version " + std::to_string(version) +
                             " is not supported (expected " + std::to_string(kDdpgVersion) + ")");
  DdpgDef def;
  read_field_record(r, def, "DDPG state: options");
  if (def.obs_dim < 1 || def.act_dim < 1 || def.obs_dim > (1 << 20) || def.act_dim > (1 << 16) ||
      def.hidden.empty() || def.hidden.size() > 16 || def.policy_delay < 1)
    throw std::runtime_error("DDPG state: sizes out of range (damaged state?)");
  for (int h : def.hidden)
    if (h < 1 || h > 4096) throw std::runtime_error("DDPG state: layer width out of range");
  auto d = std::make_unique<Ddpg>(def);
  auto get_same = [&](std::vector<float>& v, const char* what) {
    std::vector<float> in = r.get_vector<float>();
    if (in.size() != v.size())
      throw std::runtime_error(std::string("DDPG state: ") + what + " has the wrong size");
    v = std::move(in);
  };
  get_same(d->actor_, "actor");
  get_same(d->actor_t_, "actor target");
  get_same(d->actor_adam_.m(), "actor Adam m");
  get_same(d->actor_adam_.v(), "actor Adam v");
  d->actor_adam_.set_steps(r.get<int64_t>());
  for (int k = 0; k < d->critics(); ++k) {
    get_same(d->critic_[k], "critic");
    get_same(d->critic_t_[k], "critic target");
    get_same(d->critic_adam_[k].m(), "critic Adam m");
    get_same(d->critic_adam_[k].v(), "critic Adam v");
    d->critic_adam_[k].set_steps(r.get<int64_t>());
  }
  d->obs_norm_.load(r);
  d->noise_rng_ = r.get<Rng>();
  d->updates_ = r.get<int64_t>();
  d->actor_updates_ = r.get<int64_t>();
  return d;
}

}  // namespace tp
