// Behaviour cloning of a demonstrator into a Gaussian actor-critic (warm starts and the BC row).
#pragma once

#include <cstdint>
#include <vector>

#include "batch/thread_pool.h"
#include "core/config.h"
#include "core/fields.h"
#include "learners/actor_critic.h"
#include "learners/ppo_loss.h"

namespace tp {

// Behaviour cloning's options, listed once (core/fields.h): X(type, member, config key, default,
// lo, hi). Cloning is not checkpointed, so the list drives the struct and read_bc_def.
//   val_frac       share of episodes held out for validation (split by episode)
//   patience       epochs without a better validation loss before stopping
//   log_std_floor  nll: log-std is clamped from below after every step
//   log_std_after  mse: log-std is set to this once cloning ends
//   fit_normalizer fit the observation statistics to the demonstrations first
//   agree_tol      action agreement: every dimension within this of the demonstrator's
#define TP_BC_FIELDS(X)                                       \
  X(BcLoss, loss, "loss", BcLoss::mse, 0, 0)                  \
  X(double, lr, "lr", 1e-3, 0.0, 1.0)                         \
  X(int, epochs, "epochs", 20, 1, 100000)                     \
  X(int, minibatch, "minibatch", 256, 1, 1 << 24)             \
  X(double, val_frac, "val_frac", 0.2, 0.0, 0.9)              \
  X(int, patience, "patience", 5, 1, 100000)                  \
  X(double, log_std_floor, "log_std_floor", -2.0, -10.0, 2.0) \
  X(double, log_std_after, "log_std_after", 0.0, -5.0, 2.0)   \
  X(bool, fit_normalizer, "fit_normalizer", true, 0, 0)       \
  X(double, agree_tol, "agree_tol", 0.1, 0.0, 2.0)            \
  X(uint64_t, seed, "seed", 1, 0, INT64_MAX)

struct BcDef {
  TP_BC_FIELDS(TP_FIELD_DECLARE)
  double adam_eps = 1e-8;  // not an option (never was): Adam's epsilon for cloning
};
TP_FIELD_VISITORS(BcDef, TP_BC_FIELDS)

BcDef read_bc_def(const Config& c);

// Demonstration pairs, raw observations and actions in the policy's normalised action space.
struct BcData {
  int obs_dim = 0, act_dim = 0;
  std::vector<float> obs, act;   // [n x dim] row-major
  std::vector<int64_t> episode;  // episode id of each row (train/validation split by episode)
  int size() const { return static_cast<int>(episode.size()); }
};

// X(type, name): the statistics of one cloning run.
#define TP_BC_STATS(X)                                                                      \
  X(double, train_loss)                                                                     \
  X(double, val_loss)                                                                       \
  X(double, val_agreement) /* share of validation rows whose clipped mean action matches */ \
  X(int, epochs)                                                                            \
  X(int, best_epoch)                                                                        \
  X(int, train_rows)                                                                        \
  X(int, val_rows)

struct BcStats {
#define TP_BC_STATS_DECLARE(type, name) type name = 0;
  TP_BC_STATS(TP_BC_STATS_DECLARE)
#undef TP_BC_STATS_DECLARE
};

template <class F>
void for_each_field(const BcStats& s, F&& f) {
#define TP_BC_STATS_VISIT(type, name) f(#name, s.name);
  TP_BC_STATS(TP_BC_STATS_VISIT)
#undef TP_BC_STATS_VISIT
}

// Trains the policy's mean (and, for nll, its log-std) on the data with Adam over shuffled
// minibatches, keeping the parameters of the best validation epoch.
BcStats behaviour_clone(ActorCritic& policy, const BcData& data, const BcDef& def);

// Share of rows where every dimension of clip(mean(s), -1, 1) is within tol of the action.
double action_agreement(ActorCritic& policy, const float* obs, const float* act, int n, double tol);

}  // namespace tp
