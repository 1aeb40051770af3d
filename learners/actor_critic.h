// The PPO actor-critic: tanh/ReLU MLPs over one flat float32 vector, Gaussian head, obs normaliser.
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include "batch/policy.h"
#include "batch/thread_pool.h"
#include "core/fields.h"
#include "learners/mlp.h"
#include "learners/normalizer.h"

namespace tp {

// The network's definition, listed once (core/fields.h): X(type, member, config key, default,
// lo, hi); `hidden` is a list of whole layer widths. Read by hand beside the list (read_ppo_def),
// hence no config key here: the sizes (from the env), `shared` (the two-way choice topology =
// shared | separate) and `seed` (derived from PPO's seed).
#define TP_ACTOR_CRITIC_FIELDS(X)                                             \
  X(int, obs_dim, nullptr, 0, 0, 0)                                           \
  X(int, act_dim, nullptr, 0, 0, 0)                                           \
  X(std::vector<int>, hidden, "hidden", (std::vector<int>{64, 64}), 1, 16384) \
  X(Activation, activation, "activation", Activation::tanh, 0, 0)             \
  /* one trunk with mean and value heads (the paper); false: two MLPs */      \
  X(bool, shared, nullptr, true, 0, 0)                                        \
  X(double, log_std_init, "log_std_init", 0.0, -5.0, 2.0)                     \
  X(bool, normalize_obs, "norm_obs", true, 0, 0)                              \
  X(double, obs_clip, "obs_clip", 10.0, 1e-3, 1e6)                            \
  X(uint64_t, seed, nullptr, 0, 0, 0)                                         \
  /* how the networks' products run (learners/gemm.h) */                      \
  X(Precision, precision, "precision", Precision::fp32, 0, 0)

struct ActorCriticDef {
  TP_ACTOR_CRITIC_FIELDS(TP_FIELD_DECLARE)
  // A second value output for RND's intrinsic return (learners/rnd.h): a head on the shared
  // trunk, or a third MLP beside the separate critic. Not a field: it follows PPO's RND
  // option, so checkpoints without RND keep their bytes.
  bool int_value = false;
};
TP_FIELD_VISITORS(ActorCriticDef, TP_ACTOR_CRITIC_FIELDS)

// Canonical parameter order (fixed; checksums and checkpoints depend on it):
//   separate: actor MLP layers (W, b each), critic MLP layers, [intrinsic critic layers], log-std;
//   shared:   trunk layers, mean head (W, b), value head (W, b), [intrinsic head (W, b)], log-std.
// The bracketed blocks exist with int_value only; without them the layout is the same as before.
// Each W is out x in, column-major (PyTorch's weight transposed in memory).
//
// Threads: work is cut into two fixed lanes whatever the pool size, so results never depend on
// the thread count. Separate topology: lane 0 is the actor, lane 1 the critic, each over the
// whole batch with single-threaded products (a whole network per core beats splitting every
// product). Shared: lane k is a fixed half of the batch columns with its own gradient buffer;
// the halves' gradients are summed in lane order.
class ActorCritic : public BatchPolicy {
 public:
  ActorCritic(const ActorCriticDef& def, ThreadPool* pool);

  const ActorCriticDef& def() const { return def_; }
  int obs_dim() const override { return def_.obs_dim; }
  int act_dim() const override { return def_.act_dim; }

  // BatchPolicy: raw observations in, normalised with the frozen statistics.
  void act(const float* obs, int n, const float* noise, bool deterministic, float* action,
           float* logp, float* value) override;
  void value(const float* obs, int n, float* value) override;
  // log pi(action | obs) under the current parameters, no gradient (AIRL's expert term).
  void log_prob(const float* obs, const float* action, int n, float* logp) override;

  // Training path on normalised observations, column-major obs_dim x M (sample j = column j).
  // need_int: also the intrinsic value (int_value networks only; collection never asks for it).
  void forward(const float* obs, int M, bool need_mean = true, bool need_value = true,
               bool need_int = false);
  // forward()'s outputs without the activations a backward() needs: each network in blocks of
  // columns that stay in cache (Mlp::evaluate): the same values up to the last bits.
  void evaluate(const float* obs, int M, bool need_mean = true, bool need_value = true);
  const float* mean() const;        // act_dim x M after forward()
  const float* values() const;      // M after forward()
  const float* int_values() const;  // M after forward() with need_int
  // Writes every gradient except log-std's (the loss head writes that one directly). dmean,
  // dvalue and dint are consumed (overwritten); a null one counts as zero.
  void backward(const float* obs, int M, float* dmean, float* dvalue, float* dint = nullptr);
  // The intrinsic value of n normalised observations (no mean, no extrinsic value: the
  // collector never asks for it, so PPO computes it for a whole rollout at once).
  void int_value(const float* obs, int n, float* out);
  bool has_int_value() const { return def_.int_value; }

  // Separate topology only: one network's passes (0 = actor, 1 = critic and the intrinsic critic
  // when there is one), so a caller can run each network's forward, loss and backward on its own
  // lane in a single dispatch.
  bool separate() const { return !def_.shared; }
  void forward_network(int net, const float* obs, int M);
  void backward_network(int net, const float* obs, int M, float* dout, float* dint = nullptr);
  // [begin, end) of a network's parameters in the flat vector (log-std excluded).
  size_t network_begin(int net) const { return net == 0 ? actor_off_ : critic_off_; }
  size_t network_end(int net) const { return net == 0 ? critic_off_ : log_std_off_; }

  std::vector<float>& params() { return params_; }
  const std::vector<float>& params() const { return params_; }
  std::vector<float>& grads() { return grads_; }
  size_t log_std_offset() const { return log_std_off_; }
  float* log_std() { return params_.data() + log_std_off_; }
  const float* log_std() const { return params_.data() + log_std_off_; }
  float* log_std_grad() { return grads_.data() + log_std_off_; }
  // (name, offset, size) of every parameter block in canonical order.
  struct Block {
    std::string name;
    size_t offset, size;
  };
  std::vector<Block> layout() const;
  double checksum() const;  // sum of all parameters in double, canonical order

  ObsNormalizer& obs_normalizer() { return obs_norm_; }
  const ObsNormalizer& obs_normalizer() const { return obs_norm_; }

  ThreadPool* pool() const { return pool_; }
  void set_pool(ThreadPool* pool) { pool_ = pool; }
  // Runs fn(lane) for lane 0 and 1, on two threads when the pool has them.
  template <class F>
  void run_lanes(int lanes, const F& fn);

  // Matrix-multiply FLOPs per sample (as counted by the torch peer).
  double forward_flops() const;
  double train_flops() const;  // forward + weight gradients + input gradients (not the first's)

 private:
  // Separate topology: the actor on lane 0, the critics on lane 1, each a training forward or,
  // with evaluate_only, Mlp::evaluate.
  void separate_passes(const float* obs, int M, bool need_mean, bool need_value, bool need_int,
                       bool evaluate_only);

  struct Chunk {
    Mlp<float> trunk, mean_head, value_head, int_head;
    std::vector<float> grad;              // lane 1's private gradient buffer (lane 0 writes grads_)
    std::vector<float> dtrunk, dtrunk_v;  // dL/d(trunk output) from the mean and value heads
  };
  void chunk_bounds(int M, int lane, int& begin, int& end) const;
  int chunk_count(int M) const { return M >= 64 ? 2 : 1; }

  ActorCriticDef def_;
  ThreadPool* pool_;
  ObsNormalizer obs_norm_;
  std::vector<float> params_, grads_;
  size_t actor_off_ = 0, critic_off_ = 0, log_std_off_ = 0;
  size_t trunk_off_ = 0, mhead_off_ = 0, vhead_off_ = 0;
  size_t int_off_ = 0;  // the intrinsic head or critic (int_value), else log_std_off_
  Mlp<float> actor_, critic_, int_critic_;  // separate topology
  Chunk chunks_[2];                         // shared topology
  std::vector<float> mean_buf_, value_buf_, int_buf_, obs_buf_;
};

template <class F>
void ActorCritic::run_lanes(int lanes, const F& fn) {
  if (lanes > 1 && pool_ != nullptr && pool_->size() > 1) {
    pool_->parallel_for(lanes, 1, [&](int, int b, int e) {
      for (int l = b; l < e; ++l) fn(l);
    });
  } else {
    for (int l = 0; l < lanes; ++l) fn(l);
  }
}

// Orthogonal matrix (out x in, column-major) scaled by gain: QR of a Gaussian matrix with the
// columns of Q multiplied by the signs of R's diagonal, transposed when wider than tall.
void orthogonal_init(int out, int in, double gain, uint64_t seed, double* w);

}  // namespace tp
