// Running statistics with Chan et al.'s merge, and the observation and reward normalisers.
#include "learners/normalizer.h"

#include <algorithm>
#include <cmath>
#include <stdexcept>
#include <string>

namespace tp {

RunningMeanStd::RunningMeanStd(int dim) : mean_(dim, 0.0), var_(dim, 1.0) {}

void RunningMeanStd::merge(double n_b, const double* mean_b, const double* var_b) {
  if (n_b <= 0) return;
  const double n = count_, tot = n + n_b;
  for (int j = 0; j < dim(); ++j) {
    const double delta = mean_b[j] - mean_[j];
    const double m2 = var_[j] * n + var_b[j] * n_b + delta * delta * n * n_b / tot;
    mean_[j] += delta * n_b / tot;
    var_[j] = m2 / tot;
  }
  count_ = tot;
}

namespace {

// The mean and population variance of n rows of d values, summed in double.
template <class T>
void batch_moments(const T* rows, int n, int d, double* mean, double* var) {
  for (int j = 0; j < d; ++j) mean[j] = 0.0, var[j] = 0.0;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) mean[j] += double(rows[size_t(i) * d + j]);
  for (int j = 0; j < d; ++j) mean[j] /= n;
  for (int i = 0; i < n; ++i)
    for (int j = 0; j < d; ++j) {
      const double e = double(rows[size_t(i) * d + j]) - mean[j];
      var[j] += e * e;
    }
  for (int j = 0; j < d; ++j) var[j] /= n;
}

}  // namespace

template <class T>
void RunningMeanStd::update_rows(const T* rows, int n) {
  if (n <= 0) return;
  const int d = dim();
  scratch_mean_.resize(d);
  scratch_var_.resize(d);
  batch_moments(rows, n, d, scratch_mean_.data(), scratch_var_.data());
  merge(n, scratch_mean_.data(), scratch_var_.data());
}

template <class T>
void RunningMeanStd::summarize(const T* rows, int n, int dim, double* out) {
  out[0] = n > 0 ? n : 0;
  if (n > 0) {
    batch_moments(rows, n, dim, out + 1, out + 1 + dim);
  } else {
    std::fill(out + 1, out + 1 + 2 * size_t(dim), 0.0);
  }
}
template void RunningMeanStd::summarize(const float*, int, int, double*);
template void RunningMeanStd::summarize(const double*, int, int, double*);

void RunningMeanStd::merge_summaries(const double* summaries, int K) {
  // Chan's merge from an empty batch (count 0) over the summaries in order gives the combined
  // batch's count, mean and variance; it then enters the statistics as one batch.
  const int d = dim();
  const size_t stride = 2 * size_t(d) + 1;
  double n = 0;
  scratch_mean_.assign(d, 0.0);
  scratch_var_.assign(d, 0.0);
  for (int k = 0; k < K; ++k) {
    const double* s = summaries + size_t(k) * stride;
    const double nb = s[0];
    if (nb <= 0) continue;
    if (n == 0) {  // the first batch is copied, not scaled by nb / nb
      std::copy_n(s + 1, d, scratch_mean_.begin());
      std::copy_n(s + 1 + d, d, scratch_var_.begin());
      n = nb;
      continue;
    }
    const double tot = n + nb;
    for (int j = 0; j < d; ++j) {
      const double delta = s[1 + j] - scratch_mean_[j];
      const double m2 = scratch_var_[j] * n + s[1 + d + j] * nb + delta * delta * n * nb / tot;
      scratch_mean_[j] += delta * nb / tot;
      scratch_var_[j] = m2 / tot;
    }
    n = tot;
  }
  merge(n, scratch_mean_.data(), scratch_var_.data());
}

void RunningMeanStd::update(const float* rows, int n) {
  update_rows(rows, n);
}
void RunningMeanStd::update(const double* rows, int n) {
  update_rows(rows, n);
}

void RunningMeanStd::save(ByteWriter& w) const {
  w.put<double>(count_);
  w.put_vector(mean_);
  w.put_vector(var_);
}

void RunningMeanStd::load(ByteReader& r) {
  const double c = r.get<double>();
  auto m = r.get_vector<double>();
  auto v = r.get_vector<double>();
  if (m.size() != mean_.size() || v.size() != var_.size())
    throw std::runtime_error("normaliser statistics have dimension " + std::to_string(m.size()) +
                             ", expected " + std::to_string(mean_.size()));
  count_ = c;
  mean_ = std::move(m);
  var_ = std::move(v);
}

ObsNormalizer::ObsNormalizer(int dim, bool enabled, double clip)
    : rms_(dim), enabled_(enabled), clip_(clip) {
  refresh();
}

void ObsNormalizer::refresh() {
  const int d = rms_.dim();
  offset_.resize(d);
  scale_.resize(d);
  for (int j = 0; j < d; ++j) {
    offset_[j] = static_cast<float>(rms_.mean()[j]);
    scale_[j] = static_cast<float>(1.0 / std::sqrt(rms_.var()[j] + 1e-8));
  }
}

void ObsNormalizer::normalize(const float* rows, int n, float* out) const {
  const int d = dim();
  const size_t total = size_t(n) * d;
  if (!enabled_) {
    if (out != rows) std::copy(rows, rows + total, out);
    return;
  }
  const float c = static_cast<float>(clip_);
  for (int i = 0; i < n; ++i) {
    const float* x = rows + size_t(i) * d;
    float* y = out + size_t(i) * d;
    for (int j = 0; j < d; ++j) y[j] = std::clamp((x[j] - offset_[j]) * scale_[j], -c, c);
  }
}

void ObsNormalizer::update(const float* rows, int n, int batch, Communicator* comm) {
  if (!enabled_) return;
  batch = std::max(batch, 1);
  if (!comm || comm->size() == 1) {
    for (int s = 0; s < n; s += batch)
      rms_.update(rows + size_t(s) * dim(), std::min(batch, n - s));
    refresh();
    return;
  }
  // Every rank's batch summaries in one allgather, then batch by batch in rank order.
  const int d = dim(), K = comm->size(), nb = (n + batch - 1) / batch;
  const size_t stride = 2 * size_t(d) + 1;
  std::vector<double> mine(size_t(nb) * stride), all(mine.size() * K);
  for (int b = 0; b < nb; ++b)
    RunningMeanStd::summarize(rows + size_t(b) * batch * d, std::min(batch, n - b * batch), d,
                              &mine[size_t(b) * stride]);
  comm->allgather(mine, all);
  std::vector<double> step(stride * K);
  for (int b = 0; b < nb; ++b) {
    for (int k = 0; k < K; ++k)
      std::copy_n(&all[(size_t(k) * nb + b) * stride], stride, &step[size_t(k) * stride]);
    rms_.merge_summaries(step.data(), K);
  }
  refresh();
}

void ObsNormalizer::save(ByteWriter& w) const {
  w.put<uint8_t>(enabled_);
  w.put<double>(clip_);
  rms_.save(w);
}

void ObsNormalizer::load(ByteReader& r) {
  enabled_ = r.get<uint8_t>() != 0;
  clip_ = r.get<double>();
  rms_.load(r);
  refresh();
}

RewardNormalizer::RewardNormalizer(int n, double gamma, bool enabled, double clip)
    : ret_(n, 0.0), gamma_(gamma), clip_(clip), enabled_(enabled) {}

void RewardNormalizer::apply(int T, int N, const float* rewards, const uint8_t* terminated,
                             const uint8_t* truncated, float* out, Communicator* comm) {
  if (N != static_cast<int>(ret_.size()))
    throw std::invalid_argument("reward normaliser was made for " + std::to_string(ret_.size()) +
                                " instances, the rollout has " + std::to_string(N));
  const size_t total = size_t(T) * N;
  if (!enabled_) {
    if (out != rewards) std::copy(rewards, rewards + total, out);
    return;
  }
  std::vector<double> all;  // data-parallel: every rank's summary of its returns at each step
  const bool across = comm && comm->size() > 1;
  if (across) {
    // The returns do not depend on the scale, so each rank's are known before any is merged:
    // one allgather for the whole rollout instead of one per step.
    std::vector<double> ret = ret_, mine(size_t(T) * 3);
    for (int t = 0; t < T; ++t) {
      const size_t base = size_t(t) * N;
      for (int i = 0; i < N; ++i) ret[i] = ret[i] * gamma_ + double(rewards[base + i]);
      RunningMeanStd::summarize(ret.data(), N, 1, &mine[size_t(t) * 3]);
      for (int i = 0; i < N; ++i)
        if (terminated[base + i] || truncated[base + i]) ret[i] = 0.0;
    }
    all.resize(mine.size() * comm->size());
    comm->allgather(mine, all);
  }
  std::vector<double> step;
  for (int t = 0; t < T; ++t) {
    const size_t base = size_t(t) * N;
    for (int i = 0; i < N; ++i) ret_[i] = ret_[i] * gamma_ + double(rewards[base + i]);
    if (across) {
      const int K = comm->size();
      step.resize(size_t(K) * 3);
      for (int k = 0; k < K; ++k)
        std::copy_n(&all[(size_t(k) * T + t) * 3], 3, &step[size_t(k) * 3]);
      rms_.merge_summaries(step.data(), K);
    } else {
      rms_.update(ret_.data(), N);
    }
    const double inv = 1.0 / std::sqrt(rms_.var()[0] + 1e-8);
    for (int i = 0; i < N; ++i) {
      out[base + i] =
          static_cast<float>(std::clamp(double(rewards[base + i]) * inv, -clip_, clip_));
      if (terminated[base + i] || truncated[base + i]) ret_[i] = 0.0;
    }
  }
}

void RewardNormalizer::save(ByteWriter& w) const {
  w.put<uint8_t>(enabled_);
  w.put<double>(gamma_);
  w.put<double>(clip_);
  w.put_vector(ret_);
  rms_.save(w);
}

void RewardNormalizer::load(ByteReader& r) {
  enabled_ = r.get<uint8_t>() != 0;
  gamma_ = r.get<double>();
  clip_ = r.get<double>();
  auto ret = r.get_vector<double>();
  if (ret.size() != ret_.size())
    throw std::runtime_error("reward normaliser state is for " + std::to_string(ret.size()) +
                             " instances, this learner has " + std::to_string(ret_.size()));
  ret_ = std::move(ret);
  rms_.load(r);
}

}  // namespace tp
