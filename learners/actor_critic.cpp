// Actor-critic networks: initialisation, batched inference for rollouts, and the training passes.
#include "learners/actor_critic.h"

#include <Eigen/Dense>

#include <algorithm>
#include <cmath>
#include <stdexcept>

#include "core/rng.h"
#include "learners/gaussian.h"
#include "learners/memory.h"

namespace tp {

void orthogonal_init(int out, int in, double gain, uint64_t seed, double* w) {
  const int big = std::max(out, in), small = std::min(out, in);
  Rng rng(seed);
  Eigen::MatrixXd g(big, small);
  for (int c = 0; c < small; ++c)
    for (int r = 0; r < big; ++r) g(r, c) = rng.normal();
  Eigen::HouseholderQR<Eigen::MatrixXd> qr(g);
  Eigen::MatrixXd q = qr.householderQ() * Eigen::MatrixXd::Identity(big, small);
  const Eigen::MatrixXd& rr = qr.matrixQR();
  for (int c = 0; c < small; ++c)
    if (rr(c, c) < 0) q.col(c) = -q.col(c);
  Eigen::Map<Eigen::MatrixXd> W(w, out, in);
  if (out >= in) {
    W = gain * q;
  } else {
    W = gain * q.transpose();
  }
}

namespace {

// Writes orthogonal weights and zero biases for every layer of `shape` into p.
void init_mlp(const MlpShape& shape, float* p, uint64_t seed, uint64_t net, double hidden_gain,
              double out_gain) {
  for (int l = 0; l < shape.layers(); ++l) {
    const int no = shape.layer_out(l), ni = shape.layer_in(l);
    const bool last = l + 1 == shape.layers();
    std::vector<double> w(size_t(no) * ni);
    orthogonal_init(no, ni, last ? out_gain : hidden_gain, derive_seed(seed, net, l), w.data());
    float* W = p + shape.weight_offset(l);
    for (size_t k = 0; k < w.size(); ++k) W[k] = static_cast<float>(w[k]);
    std::fill(p + shape.bias_offset(l), p + shape.bias_offset(l) + no, 0.0f);
  }
}

double train_flops_of(const MlpShape& s, bool first_needs_dx) {
  double f = 2.0 * s.forward_flops();
  for (int l = first_needs_dx ? 0 : 1; l < s.layers(); ++l)
    f += 2.0 * s.layer_in(l) * s.layer_out(l);
  return f;
}

}  // namespace

ActorCritic::ActorCritic(const ActorCriticDef& def, ThreadPool* pool)
    : def_(def), pool_(pool), obs_norm_(def.obs_dim, def.normalize_obs, def.obs_clip) {
  tune_allocator();
  if (def.obs_dim < 1 || def.act_dim < 1)
    throw std::invalid_argument("actor-critic needs obs_dim and act_dim >= 1");
  if (def.hidden.empty()) throw std::invalid_argument("config key 'hidden' must list >= 1 layer");
  for (int h : def.hidden)
    if (h < 1 || h > 16384)
      throw std::invalid_argument("config key 'hidden': layer width " + std::to_string(h) +
                                  " is out of range; allowed [1, 16384]");
  const double root2 = std::sqrt(2.0);
  if (!def.shared) {
    MlpShape a{def.obs_dim, def.hidden, def.act_dim, def.activation, false};
    MlpShape c{def.obs_dim, def.hidden, 1, def.activation, false};
    actor_ = Mlp<float>(a, def.precision);
    critic_ = Mlp<float>(c, def.precision);
    actor_off_ = 0;
    critic_off_ = a.param_count();
    int_off_ = critic_off_ + c.param_count();
    if (def.int_value) int_critic_ = Mlp<float>(c, def.precision);
    log_std_off_ = int_off_ + (def.int_value ? c.param_count() : 0);
    params_.assign(log_std_off_ + def.act_dim, 0.0f);
    init_mlp(a, params_.data() + actor_off_, def.seed, 0, root2, 0.01);
    init_mlp(c, params_.data() + critic_off_, def.seed, 1, root2, 1.0);
    if (def.int_value) init_mlp(c, params_.data() + int_off_, def.seed, 2, root2, 1.0);
  } else {
    std::vector<int> inner(def.hidden.begin(), def.hidden.end() - 1);
    const int H = def.hidden.back();
    MlpShape t{def.obs_dim, inner, H, def.activation, true};
    MlpShape m{H, {}, def.act_dim, def.activation, false};
    MlpShape v{H, {}, 1, def.activation, false};
    for (auto& c : chunks_) {
      c.trunk = Mlp<float>(t, def.precision);
      c.mean_head = Mlp<float>(m, def.precision);
      c.value_head = Mlp<float>(v, def.precision);
      if (def.int_value) c.int_head = Mlp<float>(v, def.precision);
    }
    trunk_off_ = 0;
    mhead_off_ = t.param_count();
    vhead_off_ = mhead_off_ + m.param_count();
    int_off_ = vhead_off_ + v.param_count();
    log_std_off_ = int_off_ + (def.int_value ? v.param_count() : 0);
    params_.assign(log_std_off_ + def.act_dim, 0.0f);
    // The trunk's last layer is a hidden layer: gain sqrt(2).
    init_mlp(t, params_.data() + trunk_off_, def.seed, 0, root2, root2);
    init_mlp(m, params_.data() + mhead_off_, def.seed, 1, root2, 0.01);
    init_mlp(v, params_.data() + vhead_off_, def.seed, 2, root2, 1.0);
    if (def.int_value) init_mlp(v, params_.data() + int_off_, def.seed, 3, root2, 1.0);
    chunks_[1].grad.assign(params_.size(), 0.0f);
  }
  for (int j = 0; j < def.act_dim; ++j) params_[log_std_off_ + j] = float(def.log_std_init);
  grads_.assign(params_.size(), 0.0f);
}

std::vector<ActorCritic::Block> ActorCritic::layout() const {
  std::vector<Block> out;
  auto add_mlp = [&](const std::string& net, const MlpShape& s, size_t base) {
    for (int l = 0; l < s.layers(); ++l) {
      out.push_back({net + "." + std::to_string(l) + ".W", base + s.weight_offset(l),
                     size_t(s.layer_out(l)) * s.layer_in(l)});
      out.push_back(
          {net + "." + std::to_string(l) + ".b", base + s.bias_offset(l), size_t(s.layer_out(l))});
    }
  };
  if (!def_.shared) {
    add_mlp("actor", actor_.shape(), actor_off_);
    add_mlp("critic", critic_.shape(), critic_off_);
    if (def_.int_value) add_mlp("int_critic", int_critic_.shape(), int_off_);
  } else {
    add_mlp("trunk", chunks_[0].trunk.shape(), trunk_off_);
    add_mlp("mean_head", chunks_[0].mean_head.shape(), mhead_off_);
    add_mlp("value_head", chunks_[0].value_head.shape(), vhead_off_);
    if (def_.int_value) add_mlp("int_value_head", chunks_[0].int_head.shape(), int_off_);
  }
  out.push_back({"log_std", log_std_off_, size_t(def_.act_dim)});
  return out;
}

double ActorCritic::checksum() const {
  double s = 0;
  for (float p : params_) s += double(p);
  return s;
}

double ActorCritic::forward_flops() const {
  if (!def_.shared) return actor_.shape().forward_flops() + critic_.shape().forward_flops();
  const auto& c = chunks_[0];
  return c.trunk.shape().forward_flops() + c.mean_head.shape().forward_flops() +
         c.value_head.shape().forward_flops();
}

double ActorCritic::train_flops() const {
  if (!def_.shared)
    return train_flops_of(actor_.shape(), false) + train_flops_of(critic_.shape(), false);
  const auto& c = chunks_[0];
  return train_flops_of(c.trunk.shape(), false) + train_flops_of(c.mean_head.shape(), true) +
         train_flops_of(c.value_head.shape(), true);
}

void ActorCritic::chunk_bounds(int M, int lane, int& begin, int& end) const {
  if (chunk_count(M) == 1) {
    begin = 0, end = lane == 0 ? M : 0;
    return;
  }
  const int half = std::min(M, (M / 2 + 15) / 16 * 16);
  begin = lane == 0 ? 0 : half;
  end = lane == 0 ? half : M;
}

void ActorCritic::forward(const float* obs, int M, bool need_mean, bool need_value, bool need_int) {
  need_int = need_int && def_.int_value;
  const float* p = params_.data();
  const int od = def_.obs_dim, A = def_.act_dim;
  if (!def_.shared) {
    separate_passes(obs, M, need_mean, need_value, need_int, false);
    return;
  }
  if (mean_buf_.size() < size_t(M) * A) {
    mean_buf_.resize(size_t(M) * A);
    value_buf_.resize(M);
    if (def_.int_value) int_buf_.resize(M);
  }
  run_lanes(chunk_count(M), [&](int lane) {
    int b, e;
    chunk_bounds(M, lane, b, e);
    const int n = e - b;
    if (n <= 0) return;
    Chunk& c = chunks_[lane];
    c.trunk.forward(p + trunk_off_, obs + size_t(b) * od, n);
    if (need_mean) {
      c.mean_head.forward(p + mhead_off_, c.trunk.output(), n);
      std::copy(c.mean_head.output(), c.mean_head.output() + size_t(n) * A,
                mean_buf_.data() + size_t(b) * A);
    }
    if (need_value) {
      c.value_head.forward(p + vhead_off_, c.trunk.output(), n);
      std::copy(c.value_head.output(), c.value_head.output() + n, value_buf_.data() + b);
    }
    if (need_int) {
      c.int_head.forward(p + int_off_, c.trunk.output(), n);
      std::copy(c.int_head.output(), c.int_head.output() + n, int_buf_.data() + b);
    }
  });
}

void ActorCritic::evaluate(const float* obs, int M, bool need_mean, bool need_value) {
  if (def_.shared) {  // the shared trunk is already cut into lanes of columns
    forward(obs, M, need_mean, need_value);
    return;
  }
  separate_passes(obs, M, need_mean, need_value, false, true);
}

void ActorCritic::separate_passes(const float* obs, int M, bool need_mean, bool need_value,
                                  bool need_int, bool evaluate_only) {
  const float* p = params_.data();
  auto pass = [&](Mlp<float>& net, size_t off) {
    if (evaluate_only)
      net.evaluate(p + off, obs, M);
    else
      net.forward(p + off, obs, M);
  };
  auto critics = [&] {
    if (need_value) pass(critic_, critic_off_);
    if (need_int) pass(int_critic_, int_off_);
  };
  if (need_mean && (need_value || need_int)) {
    run_lanes(2, [&](int lane) {
      if (lane == 0)
        pass(actor_, actor_off_);
      else
        critics();
    });
  } else if (need_mean) {
    pass(actor_, actor_off_);
  } else {
    critics();
  }
}

const float* ActorCritic::mean() const {
  return def_.shared ? mean_buf_.data() : actor_.output();
}

const float* ActorCritic::values() const {
  return def_.shared ? value_buf_.data() : critic_.output();
}

const float* ActorCritic::int_values() const {
  if (!def_.int_value) throw std::logic_error("this actor-critic has no intrinsic value");
  return def_.shared ? int_buf_.data() : int_critic_.output();
}

void ActorCritic::int_value(const float* obs, int n, float* out) {
  if (!def_.int_value) throw std::logic_error("this actor-critic has no intrinsic value");
  const float* p = params_.data();
  // Rows are independent, so a rollout goes through in pieces that keep the trunk's buffers at
  // minibatch size.
  constexpr int kPiece = 2048;
  Chunk& c = chunks_[0];
  for (int s = 0; s < n; s += kPiece) {
    const int m = std::min(kPiece, n - s);
    if (!def_.shared) {
      int_critic_.forward(p + int_off_, obs + size_t(s) * def_.obs_dim, m);
      std::copy(int_critic_.output(), int_critic_.output() + m, out + s);
      continue;
    }
    c.trunk.forward(p + trunk_off_, obs + size_t(s) * def_.obs_dim, m);
    c.int_head.forward(p + int_off_, c.trunk.output(), m);
    std::copy(c.int_head.output(), c.int_head.output() + m, out + s);
  }
}

void ActorCritic::backward(const float* obs, int M, float* dmean, float* dvalue, float* dint) {
  const float* p = params_.data();
  float* g = grads_.data();
  const int od = def_.obs_dim, A = def_.act_dim;
  if (!def_.shared) {
    run_lanes(2, [&](int lane) {
      if (lane == 0) {
        if (dmean)
          actor_.backward(p + actor_off_, g + actor_off_, obs, M, dmean, nullptr);
        else
          std::fill(g + actor_off_, g + critic_off_, 0.0f);
      } else if (dvalue || dint) {
        backward_network(1, obs, M, dvalue, dint);
      } else {
        std::fill(g + critic_off_, g + log_std_off_, 0.0f);
      }
    });
    return;
  }
  const int H = def_.hidden.back();
  const int chunks = chunk_count(M);
  run_lanes(chunks, [&](int lane) {
    int b, e;
    chunk_bounds(M, lane, b, e);
    const int n = e - b;
    Chunk& c = chunks_[lane];
    float* gl = lane == 0 ? g : c.grad.data();
    if (n <= 0) {
      std::fill(gl, gl + log_std_off_, 0.0f);
      return;
    }
    if (c.dtrunk.size() < size_t(H) * n) {
      c.dtrunk.resize(size_t(H) * n);
      c.dtrunk_v.resize(size_t(H) * n);
    }
    float* dtv = c.dtrunk_v.data();
    float* dtrunk = c.dtrunk.data();
    const float* trunk_out = c.trunk.output();
    if (dmean) {
      c.mean_head.backward(p + mhead_off_, gl + mhead_off_, trunk_out, n, dmean + size_t(b) * A,
                           dtrunk);
    } else {
      std::fill(gl + mhead_off_, gl + vhead_off_, 0.0f);
      std::fill(dtrunk, dtrunk + size_t(H) * n, 0.0f);
    }
    if (dvalue) {
      c.value_head.backward(p + vhead_off_, gl + vhead_off_, trunk_out, n, dvalue + b, dtv);
      for (size_t k = 0; k < size_t(H) * n; ++k) dtrunk[k] += dtv[k];
    } else {
      std::fill(gl + vhead_off_, gl + int_off_, 0.0f);
    }
    if (def_.int_value) {
      if (dint) {
        c.int_head.backward(p + int_off_, gl + int_off_, trunk_out, n, dint + b, dtv);
        for (size_t k = 0; k < size_t(H) * n; ++k) dtrunk[k] += dtv[k];
      } else {
        std::fill(gl + int_off_, gl + log_std_off_, 0.0f);
      }
    }
    c.trunk.backward(p + trunk_off_, gl + trunk_off_, obs + size_t(b) * od, n, dtrunk, nullptr);
  });
  if (chunks == 2) {
    const float* g1 = chunks_[1].grad.data();
    const size_t n = log_std_off_, half = (n / 2 + 15) / 16 * 16;
    run_lanes(2, [&](int lane) {
      const size_t b = lane == 0 ? 0 : std::min(half, n), e = lane == 0 ? std::min(half, n) : n;
      for (size_t k = b; k < e; ++k) g[k] += g1[k];
    });
  }
}

void ActorCritic::forward_network(int net, const float* obs, int M) {
  if (def_.shared) throw std::logic_error("forward_network needs the separate topology");
  if (net == 0) {
    actor_.forward(params_.data() + actor_off_, obs, M);
    return;
  }
  critic_.forward(params_.data() + critic_off_, obs, M);
  if (def_.int_value) int_critic_.forward(params_.data() + int_off_, obs, M);
}

void ActorCritic::backward_network(int net, const float* obs, int M, float* dout, float* dint) {
  if (def_.shared) throw std::logic_error("backward_network needs the separate topology");
  const float* p = params_.data();
  float* g = grads_.data();
  if (net == 0) {
    actor_.backward(p + actor_off_, g + actor_off_, obs, M, dout, nullptr);
    return;
  }
  if (dout)
    critic_.backward(p + critic_off_, g + critic_off_, obs, M, dout, nullptr);
  else
    std::fill(g + critic_off_, g + int_off_, 0.0f);
  if (!def_.int_value) return;
  if (dint)
    int_critic_.backward(p + int_off_, g + int_off_, obs, M, dint, nullptr);
  else
    std::fill(g + int_off_, g + log_std_off_, 0.0f);
}

void ActorCritic::act(const float* obs, int n, const float* noise, bool deterministic,
                      float* action, float* logp, float* value) {
  const int od = def_.obs_dim, A = def_.act_dim;
  if (obs_buf_.size() < size_t(n) * od) obs_buf_.resize(size_t(n) * od);
  obs_norm_.normalize(obs, n, obs_buf_.data());
  evaluate(obs_buf_.data(), n, true, true);
  const float* m = mean();
  const float* v = values();
  const float* ls = log_std();
  float sigma[64];
  std::vector<float> sigma_big;
  float* sg = sigma;
  if (A > 64) {
    sigma_big.resize(A);
    sg = sigma_big.data();
  }
  for (int j = 0; j < A; ++j) sg[j] = std::exp(ls[j]);
  for (int i = 0; i < n; ++i) {
    const float* mi = m + size_t(i) * A;
    float* ai = action + size_t(i) * A;
    for (int j = 0; j < A; ++j)
      ai[j] = deterministic ? mi[j] : mi[j] + sg[j] * noise[size_t(i) * A + j];
    logp[i] = static_cast<float>(gaussian_logp(A, ai, mi, ls));
    value[i] = v[i];
  }
}

void ActorCritic::value(const float* obs, int n, float* value) {
  const int od = def_.obs_dim;
  if (obs_buf_.size() < size_t(n) * od) obs_buf_.resize(size_t(n) * od);
  obs_norm_.normalize(obs, n, obs_buf_.data());
  evaluate(obs_buf_.data(), n, false, true);
  std::copy(values(), values() + n, value);
}

void ActorCritic::log_prob(const float* obs, const float* action, int n, float* logp) {
  const int od = def_.obs_dim, A = def_.act_dim;
  if (obs_buf_.size() < size_t(n) * od) obs_buf_.resize(size_t(n) * od);
  obs_norm_.normalize(obs, n, obs_buf_.data());
  // The training path on purpose: AIRL's expert term takes these log-probabilities every
  // discriminator step, and evaluate()'s last-bit differences would change the runs.
  forward(obs_buf_.data(), n, true, false);
  const float* m = mean();
  for (int i = 0; i < n; ++i)
    logp[i] =
        static_cast<float>(gaussian_logp(A, action + size_t(i) * A, m + size_t(i) * A, log_std()));
}

}  // namespace tp
