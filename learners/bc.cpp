// Behaviour cloning: episode-split validation, MSE or Gaussian NLL, early stopping.
#include "learners/bc.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>
#include <stdexcept>

#include "core/rng.h"
#include "learners/adam.h"

namespace tp {

BcDef read_bc_def(const Config& c) {
  BcDef d;
  read_config_fields(c, d);
  return d;
}

namespace {

// Mean loss over rows (no parameter change), in minibatches.
double eval_loss(ActorCritic& policy, const std::vector<float>& obs_n, const BcData& data,
                 const std::vector<int>& rows, const BcDef& def, std::vector<float>& mb_obs,
                 std::vector<float>& mb_act, std::vector<float>& dmean, std::vector<float>& dls) {
  const int od = data.obs_dim, A = data.act_dim;
  double sum = 0;
  for (size_t s = 0; s < rows.size(); s += def.minibatch) {
    const int M = static_cast<int>(std::min<size_t>(def.minibatch, rows.size() - s));
    for (int j = 0; j < M; ++j) {
      std::memcpy(&mb_obs[size_t(j) * od], &obs_n[size_t(rows[s + j]) * od], sizeof(float) * od);
      std::memcpy(&mb_act[size_t(j) * A], &data.act[size_t(rows[s + j]) * A], sizeof(float) * A);
    }
    policy.forward(mb_obs.data(), M, true, false);
    sum += M * bc_loss(M, A, policy.mean(), policy.log_std(), mb_act.data(), def.loss, dmean.data(),
                       dls.data());
  }
  return rows.empty() ? 0.0 : sum / rows.size();
}

}  // namespace

double action_agreement(ActorCritic& policy, const float* obs, const float* act, int n,
                        double tol) {
  const int od = policy.obs_dim(), A = policy.act_dim();
  std::vector<float> x(size_t(n) * od);
  policy.obs_normalizer().normalize(obs, n, x.data());
  policy.forward(x.data(), n, true, false);
  const float* m = policy.mean();
  int ok = 0;
  for (int i = 0; i < n; ++i) {
    bool all = true;
    for (int j = 0; j < A; ++j) {
      const double mu = std::clamp(double(m[size_t(i) * A + j]), -1.0, 1.0);
      all = all && std::abs(mu - double(act[size_t(i) * A + j])) <= tol;
    }
    ok += all;
  }
  return n > 0 ? double(ok) / n : 0.0;
}

BcStats behaviour_clone(ActorCritic& policy, const BcData& data, const BcDef& def) {
  const int od = data.obs_dim, A = data.act_dim, n = data.size();
  if (od != policy.obs_dim() || A != policy.act_dim())
    throw std::invalid_argument("demonstration sizes do not match the policy");
  if (n < 2) throw std::invalid_argument("behaviour cloning needs at least 2 demonstration rows");
  // Split by episode so neighbouring, correlated steps never straddle train and validation.
  std::vector<int64_t> eps(data.episode);
  std::sort(eps.begin(), eps.end());
  eps.erase(std::unique(eps.begin(), eps.end()), eps.end());
  Rng rng = Rng::stream(def.seed, 0x4243, 0);
  for (int i = int(eps.size()) - 1; i > 0; --i) std::swap(eps[i], eps[rng.uniform_int(0, i)]);
  const size_t n_val = eps.size() > 1 ? size_t(std::floor(def.val_frac * eps.size())) : 0;
  std::map<int64_t, bool> is_val;
  for (size_t k = 0; k < eps.size(); ++k) is_val[eps[k]] = k < n_val;
  std::vector<int> train, val;
  for (int i = 0; i < n; ++i) (is_val[data.episode[i]] ? val : train).push_back(i);
  if (train.empty()) throw std::invalid_argument("behaviour cloning: no training episodes left");

  if (def.fit_normalizer && policy.obs_normalizer().enabled()) {
    std::vector<float> tr(train.size() * od);
    for (size_t j = 0; j < train.size(); ++j)
      std::memcpy(&tr[j * od], &data.obs[size_t(train[j]) * od], sizeof(float) * od);
    policy.obs_normalizer().update(tr.data(), static_cast<int>(train.size()),
                                   static_cast<int>(train.size()));
  }
  std::vector<float> obs_n(size_t(n) * od);
  policy.obs_normalizer().normalize(data.obs.data(), n, obs_n.data());

  const int M = std::min<int>(def.minibatch, static_cast<int>(train.size()));
  std::vector<float> mb_obs(size_t(std::max(M, def.minibatch)) * od),
      mb_act(size_t(std::max(M, def.minibatch)) * A), dmean(size_t(std::max(M, def.minibatch)) * A),
      dls(A);
  Adam<float> adam(policy.params().size());
  AdamDef ad;
  ad.lr = def.lr;
  ad.eps = def.adam_eps;
  BcStats st;
  st.train_rows = static_cast<int>(train.size());
  st.val_rows = static_cast<int>(val.size());
  std::vector<float> best = policy.params();
  double best_loss = std::numeric_limits<double>::infinity();
  int since_best = 0;
  const std::vector<int>& judge = val.empty() ? train : val;
  for (int e = 0; e < def.epochs; ++e) {
    for (int i = int(train.size()) - 1; i > 0; --i)
      std::swap(train[i], train[rng.uniform_int(0, i)]);
    double sum = 0;
    int cnt = 0;
    for (size_t s = 0; s + M <= train.size(); s += M) {
      for (int j = 0; j < M; ++j) {
        std::memcpy(&mb_obs[size_t(j) * od], &obs_n[size_t(train[s + j]) * od], sizeof(float) * od);
        std::memcpy(&mb_act[size_t(j) * A], &data.act[size_t(train[s + j]) * A], sizeof(float) * A);
      }
      policy.forward(mb_obs.data(), M, true, false);
      sum += bc_loss(M, A, policy.mean(), policy.log_std(), mb_act.data(), def.loss, dmean.data(),
                     policy.log_std_grad());
      ++cnt;
      policy.backward(mb_obs.data(), M, dmean.data(), nullptr);
      adam.step(policy.params().data(), policy.grads().data(), 1.0, ad);
      if (def.loss != BcLoss::mse)
        for (int j = 0; j < A; ++j)
          policy.log_std()[j] = std::max(policy.log_std()[j], float(def.log_std_floor));
    }
    st.train_loss = cnt ? sum / cnt : 0.0;
    st.epochs = e + 1;
    const double vl = eval_loss(policy, obs_n, data, judge, def, mb_obs, mb_act, dmean, dls);
    if (vl < best_loss) {
      best_loss = vl;
      best = policy.params();
      st.best_epoch = e + 1;
      since_best = 0;
    } else if (++since_best >= def.patience) {
      break;
    }
  }
  policy.params() = best;
  st.val_loss = best_loss;
  if (def.loss == BcLoss::mse)
    for (int j = 0; j < A; ++j) policy.log_std()[j] = float(def.log_std_after);
  if (!val.empty()) {
    std::vector<float> vo(val.size() * od), va(val.size() * A);
    for (size_t j = 0; j < val.size(); ++j) {
      std::memcpy(&vo[j * od], &data.obs[size_t(val[j]) * od], sizeof(float) * od);
      std::memcpy(&va[j * A], &data.act[size_t(val[j]) * A], sizeof(float) * A);
    }
    st.val_agreement =
        action_agreement(policy, vo.data(), va.data(), static_cast<int>(val.size()), def.agree_tol);
  }
  return st;
}

}  // namespace tp
