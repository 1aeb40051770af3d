// ReplayBuffer: per-instance staging of running episodes and the ring they are committed to.
#include "learners/replay_buffer.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

#include "core/memory_limit.h"

namespace tp {
namespace {

constexpr uint32_t kReplayTag = 0x52504C31;  // "RPL1"

void check_shape(const ReplayShape& s) {
  if (s.obs_dim < 1 || s.act_dim < 1 || s.goal_dim < 0 || s.goal_dim > s.obs_dim ||
      s.instances < 1 || s.capacity < 1 || s.capacity > (int64_t(1) << 31))
    throw std::invalid_argument("replay buffer: sizes out of range (obs " +
                                std::to_string(s.obs_dim) + ", act " + std::to_string(s.act_dim) +
                                ", goal " + std::to_string(s.goal_dim) + ", capacity " +
                                std::to_string(s.capacity) + ", allowed [1, 2^31])");
}

template <class T>
void append(std::vector<T>& v, const T* p, int n) {
  v.insert(v.end(), p, p + n);
}

}  // namespace

ReplayBuffer::ReplayBuffer(const ReplayShape& shape) : shape_(shape) {
  check_shape(shape_);
  const size_t c = size_t(shape_.capacity);
  check_memory(
      double(c) * (4.0 * (2 * shape_.obs_dim + shape_.act_dim + shape_.goal_dim + 1) + 5.0),
      "a replay buffer of " + std::to_string(c) + " transitions");
  obs_.assign(c * shape_.obs_dim, 0.0f);
  next_obs_.assign(c * shape_.obs_dim, 0.0f);
  act_.assign(c * shape_.act_dim, 0.0f);
  achieved_.assign(c * shape_.goal_dim, 0.0f);
  reward_.assign(c, 0.0f);
  terminal_.assign(c, 0);
  left_.assign(c, 0);
  stage_.resize(shape_.instances);
}

void ReplayBuffer::add(int instance, const float* obs, const float* act, float reward,
                       const float* next_obs, bool terminal, const float* achieved,
                       bool episode_end) {
  if (instance < 0 || instance >= shape_.instances)
    throw std::out_of_range("replay buffer: instance " + std::to_string(instance) +
                            " out of range [0, " + std::to_string(shape_.instances - 1) + "]");
  Stage& s = stage_[instance];
  append(s.obs, obs, shape_.obs_dim);
  append(s.act, act, shape_.act_dim);
  s.reward.push_back(reward);
  append(s.next_obs, next_obs, shape_.obs_dim);
  if (shape_.goal_dim > 0) append(s.achieved, achieved, shape_.goal_dim);
  s.terminal.push_back(terminal ? 1 : 0);
  if (int64_t(s.reward.size()) > shape_.capacity)
    throw std::length_error("replay buffer: an episode of more than " +
                            std::to_string(shape_.capacity) +
                            " steps does not fit its capacity; raise buffer_size");
  if (episode_end) commit(s);
}

void ReplayBuffer::discard_staged(int instance) {
  stage_.at(instance) = Stage{};
}

void ReplayBuffer::commit(Stage& s) {
  const int64_t T = int64_t(s.reward.size());
  const int od = shape_.obs_dim, ad = shape_.act_dim, gd = shape_.goal_dim;
  for (int64_t t = 0; t < T; ++t) {
    const size_t i = size_t(head_);
    std::memcpy(&obs_[i * od], &s.obs[size_t(t) * od], sizeof(float) * od);
    std::memcpy(&next_obs_[i * od], &s.next_obs[size_t(t) * od], sizeof(float) * od);
    std::memcpy(&act_[i * ad], &s.act[size_t(t) * ad], sizeof(float) * ad);
    if (gd > 0) std::memcpy(&achieved_[i * gd], &s.achieved[size_t(t) * gd], sizeof(float) * gd);
    reward_[i] = s.reward[size_t(t)];
    terminal_[i] = s.terminal[size_t(t)];
    left_[i] = int32_t(T - 1 - t);
    head_ = (head_ + 1) % shape_.capacity;
  }
  size_ = std::min(shape_.capacity, size_ + T);
  added_ += T;
  ++episodes_;
  s = Stage{};
}

void ReplayBuffer::save(ByteWriter& w) const {
  w.put<uint32_t>(kReplayTag);
  w.put<int32_t>(shape_.obs_dim);
  w.put<int32_t>(shape_.act_dim);
  w.put<int32_t>(shape_.goal_dim);
  w.put<int32_t>(shape_.instances);
  w.put<int64_t>(shape_.capacity);
  w.put<int64_t>(head_);
  w.put<int64_t>(size_);
  w.put<int64_t>(added_);
  w.put<int64_t>(episodes_);
  // Only the filled part of the ring: a young buffer's checkpoint stays small.
  const int64_t first = size_ < shape_.capacity ? 0 : head_;
  auto put_rows = [&](const auto& v, int width) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    std::vector<T> out;
    out.reserve(size_t(size_) * width);
    for (int64_t k = 0; k < size_; ++k) {
      const size_t i = size_t((first + k) % shape_.capacity);
      out.insert(out.end(), v.begin() + i * width, v.begin() + (i + 1) * width);
    }
    w.put_vector(out);
  };
  put_rows(obs_, shape_.obs_dim);
  put_rows(act_, shape_.act_dim);
  put_rows(reward_, 1);
  put_rows(next_obs_, shape_.obs_dim);
  put_rows(achieved_, shape_.goal_dim);
  put_rows(terminal_, 1);
  put_rows(left_, 1);
  for (const Stage& s : stage_) {
    w.put_vector(s.obs);
    w.put_vector(s.act);
    w.put_vector(s.reward);
    w.put_vector(s.next_obs);
    w.put_vector(s.achieved);
    w.put_vector(s.terminal);
  }
}

void ReplayBuffer::load(ByteReader& r) {
  if (r.get<uint32_t>() != kReplayTag) throw std::runtime_error("replay buffer: bad tag");
  ReplayShape s;
  s.obs_dim = r.get<int32_t>();
  s.act_dim = r.get<int32_t>();
  s.goal_dim = r.get<int32_t>();
  s.instances = r.get<int32_t>();
  s.capacity = r.get<int64_t>();
  if (s.obs_dim != shape_.obs_dim || s.act_dim != shape_.act_dim || s.goal_dim != shape_.goal_dim ||
      s.instances != shape_.instances || s.capacity != shape_.capacity)
    throw std::runtime_error("replay buffer: stored sizes differ from this learner's");
  const int64_t head = r.get<int64_t>(), size = r.get<int64_t>();
  const int64_t added = r.get<int64_t>(), episodes = r.get<int64_t>();
  if (head < 0 || head >= s.capacity || size < 0 || size > s.capacity || added < size)
    throw std::runtime_error("replay buffer: counters out of range (damaged state?)");
  const int64_t first = size < s.capacity ? 0 : head;
  if (size < s.capacity && head != size)
    throw std::runtime_error("replay buffer: counters out of range (damaged state?)");
  auto get_rows = [&](auto& v, int width, const char* what) {
    using T = typename std::decay_t<decltype(v)>::value_type;
    const std::vector<T> in = r.template get_vector<T>();
    if (in.size() != size_t(size) * width)
      throw std::runtime_error(std::string("replay buffer: ") + what + " has the wrong size");
    for (int64_t k = 0; k < size; ++k) {
      const size_t i = size_t((first + k) % s.capacity);
      std::copy(in.begin() + size_t(k) * width, in.begin() + size_t(k + 1) * width,
                v.begin() + i * width);
    }
  };
  get_rows(obs_, s.obs_dim, "obs");
  get_rows(act_, s.act_dim, "act");
  get_rows(reward_, 1, "reward");
  get_rows(next_obs_, s.obs_dim, "next_obs");
  get_rows(achieved_, s.goal_dim, "achieved");
  get_rows(terminal_, 1, "terminal");
  get_rows(left_, 1, "left");
  for (Stage& st : stage_) {
    st.obs = r.get_vector<float>();
    st.act = r.get_vector<float>();
    st.reward = r.get_vector<float>();
    st.next_obs = r.get_vector<float>();
    st.achieved = r.get_vector<float>();
    st.terminal = r.get_vector<uint8_t>();
    const size_t T = st.reward.size();
    if (st.obs.size() != T * s.obs_dim || st.act.size() != T * s.act_dim ||
        st.next_obs.size() != T * s.obs_dim || st.achieved.size() != T * s.goal_dim ||
        st.terminal.size() != T)
      throw std::runtime_error("replay buffer: a staged episode has inconsistent sizes");
  }
  head_ = head;
  size_ = size;
  added_ = added;
  episodes_ = episodes;
  // A transition's future must lie inside the stored part: refuse states where it would not.
  for (int64_t k = 0; k < size_; ++k) {
    const int32_t l = left_[size_t(index(k))];
    if (l < 0 || k + l >= size_)
      throw std::runtime_error("replay buffer: episode bounds out of range (damaged state?)");
  }
}

}  // namespace tp
