// Running mean/variance statistics and the observation and reward normalisers built on them.
#pragma once

#include <cstdint>
#include <vector>

#include "core/bytes.h"
#include "parallel/communicator.h"

namespace tp {

// Per-feature running mean and (population) variance, merged batch by batch with Chan et al.'s
// parallel formula in double. Starts at count 1e-4, mean 0, var 1 (as SB3/CleanRL).
class RunningMeanStd {
 public:
  RunningMeanStd() = default;
  explicit RunningMeanStd(int dim);

  int dim() const { return static_cast<int>(mean_.size()); }
  double count() const { return count_; }
  const std::vector<double>& mean() const { return mean_; }
  const std::vector<double>& var() const { return var_; }

  // Merges n rows of `dim` values (row-major) as one batch.
  void update(const float* rows, int n);
  void update(const double* rows, int n);
  // Merges a batch summarised by its own count, mean and population variance.
  void merge(double n_b, const double* mean_b, const double* var_b);
  // Writes n rows' summary [n, mean[dim], var[dim]] (dim * 2 + 1 values) without merging it.
  template <class T>
  static void summarize(const T* rows, int n, int dim, double* out);
  // Merges K batch summaries (K x (2 * dim + 1), e.g. one per rank from an allgather) in their
  // order, as the one batch of their concatenated rows.
  void merge_summaries(const double* summaries, int K);

  void save(ByteWriter& w) const;
  void load(ByteReader& r);

 private:
  template <class T>
  void update_rows(const T* rows, int n);
  double count_ = 1e-4;
  std::vector<double> mean_, var_;
  std::vector<double> scratch_mean_, scratch_var_;
};

// clip((x - mean) / sqrt(var + 1e-8), -clip, clip). Frozen by default: statistics change only
// through update(), which the learner calls once per rollout after training on it, so the
// observations the policy acted on and the ones it is trained on are normalised identically.
class ObsNormalizer {
 public:
  ObsNormalizer() = default;
  ObsNormalizer(int dim, bool enabled, double clip = 10.0);

  bool enabled() const { return enabled_; }
  int dim() const { return rms_.dim(); }
  const RunningMeanStd& stats() const { return rms_; }
  RunningMeanStd& stats() { return rms_; }

  // rows: n x dim row-major in; out: same layout (may alias).
  void normalize(const float* rows, int n, float* out) const;
  // Merges rows in consecutive batches of `batch` rows (one batch per environment step). With a
  // communicator of K > 1 ranks (each with the same n and batch), batch s is merged as the
  // concatenation of every rank's batch s in rank order, so all ranks hold the same statistics.
  void update(const float* rows, int n, int batch, Communicator* comm = nullptr);
  // Recomputes the cached scale and offset from the statistics (after update or load).
  void refresh();

  void save(ByteWriter& w) const;
  void load(ByteReader& r);

  // What normalize() applies: clip((x - offset) * scale, -clip, clip), per dimension.
  const std::vector<float>& offset() const { return offset_; }
  const std::vector<float>& scale() const { return scale_; }
  double clip() const { return clip_; }

 private:
  RunningMeanStd rms_;
  bool enabled_ = false;
  double clip_ = 10.0;
  std::vector<float> offset_, scale_;
};

// Scales rewards by the running std of a per-instance discounted return (ret <- ret * gamma + r,
// reset at every episode end); no mean is subtracted, so the incentive to end or prolong
// episodes is unchanged.
class RewardNormalizer {
 public:
  RewardNormalizer() = default;
  RewardNormalizer(int n, double gamma, bool enabled, double clip = 10.0);

  bool enabled() const { return enabled_; }
  // rewards, done: [T x N]; writes the normalised rewards to out ([T x N], may alias).
  // With a communicator of K > 1 ranks (each with the same T and N), the statistics at step t
  // merge every rank's N returns in rank order, so all ranks scale by the same variance; the
  // returns themselves stay per instance, on their own rank.
  void apply(int T, int N, const float* rewards, const uint8_t* terminated,
             const uint8_t* truncated, float* out, Communicator* comm = nullptr);
  double var() const { return rms_.var()[0]; }
  const RunningMeanStd& stats() const { return rms_; }
  // Takes another normaliser's return statistics (its scale), keeping this one's per-instance
  // returns: a learner started from another one's network scales rewards as it did.
  void set_stats(const RunningMeanStd& s) { rms_ = s; }

  void save(ByteWriter& w) const;
  void load(ByteReader& r);

 private:
  RunningMeanStd rms_{1};
  std::vector<double> ret_;
  double gamma_ = 0.99, clip_ = 10.0;
  bool enabled_ = false;
};

}  // namespace tp
