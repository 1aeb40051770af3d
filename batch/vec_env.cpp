// VecEnv implementation: parallel stepping over contiguous instance ranges with auto-reset.
#include "batch/vec_env.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

#include "core/bytes.h"
#include "core/rng.h"
#include "core/sealed.h"

namespace tp {

VecEnv::VecEnv(std::unique_ptr<Domain> domain, uint64_t seed, int threads)
    : domain_(std::move(domain)),
      n_(domain_->size()),
      obs_dim_(domain_->spec().observation.dim()),
      act_dim_(domain_->spec().action.dim()),
      goal_dim_(domain_->spec().goal_dim),
      seed_(seed),
      pool_(threads),
      obs_(static_cast<size_t>(n_) * obs_dim_, 0.0f),
      final_obs_(static_cast<size_t>(n_) * obs_dim_, 0.0f),
      reward_(n_, 0.0f),
      achieved_goal_(static_cast<size_t>(n_) * goal_dim_, 0.0f),
      terminated_(n_, 0),
      truncated_(n_, 0),
      ep_return_(n_, 0.0),
      ep_len_(n_, 0),
      ep_index_(n_, 0),
      finished_(threads) {
  reset();
}

void VecEnv::reset() {
  reset(seed_);
}

void VecEnv::reset(uint64_t seed) {
  seed_ = seed;
  pool_.parallel_for(
      n_, domain_->chunk(),
      [&](int, int begin, int end) {
        for (int i = begin; i < end; ++i) {
          ep_index_[i] = 0;
          ep_len_[i] = 0;
          ep_return_[i] = 0.0;
          domain_->reset(i, derive_seed(seed_, static_cast<uint64_t>(i), 0), obs_.data());
        }
      },
      domain_->parallel_grain());
  std::fill(reward_.begin(), reward_.end(), 0.0f);
  std::fill(terminated_.begin(), terminated_.end(), 0);
  std::fill(truncated_.begin(), truncated_.end(), 0);
  for (auto& f : finished_) f.clear();
  pending_.clear();
}

void VecEnv::reset(const std::vector<int>& ids, const std::vector<uint64_t>& seeds) {
  if (ids.size() != seeds.size()) {
    throw std::invalid_argument("reset: " + std::to_string(ids.size()) + " ids but " +
                                std::to_string(seeds.size()) + " seeds");
  }
  for (size_t k = 0; k < ids.size(); ++k) {
    const int i = ids[k];
    if (i < 0 || i >= n_) {
      throw std::out_of_range("reset: instance " + std::to_string(i) + " is out of range [0, " +
                              std::to_string(n_ - 1) + "]");
    }
    ep_len_[i] = 0;
    ep_return_[i] = 0.0;
    terminated_[i] = truncated_[i] = 0;
    domain_->reset(i, seeds[k], obs_.data());
  }
}

void VecEnv::step_range(int begin, int end, const float* actions) {
  domain_->step(begin, end, actions, obs_.data(), reward_.data(), terminated_.data(),
                truncated_.data());
}

void VecEnv::step(const float* actions) {
  const int keys = static_cast<int>(domain_->spec().episode_keys.size());
  pool_.parallel_for(
      n_, domain_->chunk(),
      [&](int worker, int begin, int end) {
        step_range(begin, end, actions);
        for (int i = begin; i < end; ++i) {
          ep_return_[i] += reward_[i];
          ++ep_len_[i];
          if (goal_dim_ > 0) domain_->achieved_goal(i, &achieved_goal_[size_t(i) * goal_dim_]);
          if (!(terminated_[i] | truncated_[i])) continue;
          float* row = &obs_[size_t(i) * obs_dim_];
          std::memcpy(&final_obs_[size_t(i) * obs_dim_], row, sizeof(float) * obs_dim_);
          EpisodeRecord rec;
          rec.instance = i;
          rec.episode = ep_index_[i];
          rec.ret = ep_return_[i];
          rec.length = ep_len_[i];
          rec.terminated = terminated_[i] != 0;
          rec.info.resize(keys);
          if (keys) domain_->episode_info(i, rec.info.data());
          finished_[worker].push_back(std::move(rec));
          ++ep_index_[i];
          ep_len_[i] = 0;
          ep_return_[i] = 0.0;
          domain_->reset(i, derive_seed(seed_, static_cast<uint64_t>(i), ep_index_[i]),
                         obs_.data());
        }
      },
      domain_->parallel_grain());
  // Workers own ascending contiguous ranges, so concatenating in worker order keeps the records
  // in instance order within this step whatever the thread count.
  for (auto& f : finished_) {
    for (auto& r : f) pending_.push_back(std::move(r));
    f.clear();
  }
  total_steps_ += n_;
}

void VecEnv::demonstrate(float* actions) {
  pool_.parallel_for(
      n_, domain_->chunk(),
      [&](int, int begin, int end) { domain_->demonstrate(begin, end, actions); },
      domain_->parallel_grain());
}

std::vector<EpisodeRecord> VecEnv::take_episodes() {
  std::vector<EpisodeRecord> out;
  out.swap(pending_);
  return out;
}

std::vector<uint8_t> VecEnv::save_state() const {
  ByteWriter w;
  w.put<uint32_t>(0x56454E31);  // "VEN1"
  w.put<int32_t>(n_);
  w.put<uint64_t>(seed_);
  w.put<int64_t>(total_steps_);
  w.put_vector(obs_);
  w.put_vector(ep_return_);
  w.put_vector(ep_len_);
  w.put_vector(ep_index_);
  for (int i = 0; i < n_; ++i) w.put_vector(domain_->get_state(i));
  return seal(w.bytes());
}

void VecEnv::load_state(const std::vector<uint8_t>& bytes) {
  const Unsealed u = unseal(bytes.data(), bytes.size(), "env state");
  ByteReader r(u.data, u.size, "env state");
  if (r.get<uint32_t>() != 0x56454E31) throw std::runtime_error("env state: bad tag");
  const int n = r.get<int32_t>();
  if (n != n_) {
    throw std::runtime_error("env state holds " + std::to_string(n) + " instances, this env has " +
                             std::to_string(n_));
  }
  const uint64_t seed = r.get<uint64_t>();
  const int64_t total = r.get<int64_t>();
  auto obs = r.get_vector<float>();
  auto ret = r.get_vector<double>();
  auto len = r.get_vector<int64_t>();
  auto idx = r.get_vector<int64_t>();
  if (obs.size() != obs_.size() || ret.size() != ep_return_.size() ||
      len.size() != ep_len_.size() || idx.size() != ep_index_.size()) {
    throw std::runtime_error("env state does not match this env's shapes");
  }
  std::vector<std::vector<uint8_t>> states(n_);
  for (int i = 0; i < n_; ++i) states[i] = r.get_vector<uint8_t>();
  r.expect_done();
  for (int i = 0; i < n_; ++i) domain_->set_state(i, states[i]);
  seed_ = seed;
  total_steps_ = total;
  obs_ = std::move(obs);
  ep_return_ = std::move(ret);
  ep_len_ = std::move(len);
  ep_index_ = std::move(idx);
  pending_.clear();
}

void VecEnv::restore(int i, const std::vector<uint8_t>& domain_state, const float* obs,
                     int64_t episode_step) {
  if (i < 0 || i >= n_)
    throw std::out_of_range("restore: instance " + std::to_string(i) + " of " + std::to_string(n_));
  if (episode_step < 0) throw std::invalid_argument("restore: negative episode step");
  domain_->set_state(i, domain_state);
  std::copy(obs, obs + obs_dim_, obs_.begin() + size_t(i) * obs_dim_);
  ep_len_[i] = episode_step;
  ep_return_[i] = 0.0;
}

}  // namespace tp
