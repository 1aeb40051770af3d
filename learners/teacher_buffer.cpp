// TeacherBuffer: the replacement rule, uniform draws over the held transitions, save and load.
#include "learners/teacher_buffer.h"

#include <algorithm>
#include <cstring>
#include <stdexcept>
#include <string>

namespace tp {
namespace {

constexpr uint32_t kTeacherTag = 0x54434831;  // "TCH1"

template <class T>
void append_rows(std::vector<T>& v, const T* p, int n) {
  v.insert(v.end(), p, p + n);
}

}  // namespace

void Trajectory::append(const float* o, const float* a, float r, const float* o2, bool term, int od,
                        int ad) {
  append_rows(obs, o, od);
  append_rows(act, a, ad);
  reward.push_back(r);
  append_rows(next_obs, o2, od);
  terminal.push_back(term ? 1 : 0);
  ret += double(r);
}

Trajectory Trajectory::newest(const ReplayBuffer& b, int64_t length) {
  if (length < 1 || length > b.size())
    throw std::logic_error("Trajectory::newest: " + std::to_string(length) +
                           " transitions asked of a buffer holding " + std::to_string(b.size()));
  const int od = b.shape().obs_dim, ad = b.shape().act_dim;
  Trajectory t;
  t.obs.reserve(size_t(length) * od);
  t.next_obs.reserve(size_t(length) * od);
  t.act.reserve(size_t(length) * ad);
  for (int64_t k = b.size() - length; k < b.size(); ++k) {
    const int64_t i = b.index(k);
    t.append(b.obs(i), b.act(i), b.reward(i), b.next_obs(i), b.terminal(i), od, ad);
  }
  return t;
}

TeacherBuffer::TeacherBuffer(int obs_dim, int act_dim, int max_trajectories, int64_t capacity)
    : obs_dim_(obs_dim), act_dim_(act_dim), max_(max_trajectories), capacity_(capacity) {
  if (obs_dim < 1 || act_dim < 1 || max_trajectories < 1 || capacity < 1)
    throw std::invalid_argument("teacher buffer: sizes must be positive (obs " +
                                std::to_string(obs_dim) + ", act " + std::to_string(act_dim) +
                                ", trajectories " + std::to_string(max_trajectories) +
                                ", capacity " + std::to_string(capacity) + ")");
}

int TeacherBuffer::worst() const {
  int w = -1;
  for (int k = 0; k < trajectories(); ++k)
    if (w < 0 || traj_[size_t(k)].ret < traj_[size_t(w)].ret) w = k;
  return w;
}

double TeacherBuffer::worst_return() const {
  const int w = worst();
  return w < 0 ? 0.0 : traj_[size_t(w)].ret;
}

double TeacherBuffer::mean_return() const {
  if (traj_.empty()) return 0.0;
  double s = 0;
  for (const Trajectory& t : traj_) s += t.ret;
  return s / double(traj_.size());
}

int TeacherBuffer::from_agent() const {
  int n = 0;
  for (const Trajectory& t : traj_) n += t.from_agent ? 1 : 0;
  return n;
}

bool TeacherBuffer::offer(Trajectory t) {
  const int64_t T = t.length();
  if (T < 1 || t.obs.size() != size_t(T) * obs_dim_ || t.next_obs.size() != size_t(T) * obs_dim_ ||
      t.act.size() != size_t(T) * act_dim_ || t.terminal.size() != size_t(T))
    throw std::invalid_argument("teacher buffer: a trajectory's arrays do not match its length");
  if (!accepts(t.ret)) return false;
  if (!full()) {
    if (size_ + T > capacity_) return false;
    traj_.push_back(std::move(t));
  } else {
    const int w = worst();
    if (size_ - traj_[size_t(w)].length() + T > capacity_) return false;
    traj_[size_t(w)] = std::move(t);
  }
  index();
  return true;
}

void TeacherBuffer::index() {
  end_.resize(traj_.size());
  int64_t s = 0;
  for (size_t k = 0; k < traj_.size(); ++k) end_[k] = s += traj_[k].length();
  size_ = s;
}

std::pair<int, int64_t> TeacherBuffer::locate(int64_t k) const {
  const auto it = std::upper_bound(end_.begin(), end_.end(), k);
  const int slot = int(it - end_.begin());
  const int64_t begin = slot == 0 ? 0 : end_[size_t(slot - 1)];
  return {slot, k - begin};
}

void TeacherBuffer::sample(int first, int count, Rng& rng, DdpgBatch& out) const {
  if (count <= 0) return;
  if (size_ < 1) throw std::logic_error("teacher buffer: sampled while empty");
  if (first < 0 || first + count > out.B)
    throw std::logic_error("teacher buffer: rows outside the batch");
  const int od = obs_dim_, ad = act_dim_;
  for (int r = 0; r < count; ++r) {
    const size_t j = size_t(first + r);
    const auto [slot, t] = locate(rng.uniform_int(0, size_ - 1));
    const Trajectory& tr = traj_[size_t(slot)];
    std::memcpy(&out.obs[j * od], &tr.obs[size_t(t) * od], sizeof(float) * od);
    std::memcpy(&out.next_obs[j * od], &tr.next_obs[size_t(t) * od], sizeof(float) * od);
    std::memcpy(&out.act[j * ad], &tr.act[size_t(t) * ad], sizeof(float) * ad);
    out.reward[j] = tr.reward[size_t(t)];
    out.terminal[j] = tr.terminal[size_t(t)];
  }
}

void TeacherBuffer::sample_obs_act(int count, Rng& rng, float* obs, float* act) const {
  if (size_ < 1) throw std::logic_error("teacher buffer: sampled while empty");
  const int od = obs_dim_, ad = act_dim_;
  for (int r = 0; r < count; ++r) {
    const auto [slot, t] = locate(rng.uniform_int(0, size_ - 1));
    const Trajectory& tr = traj_[size_t(slot)];
    std::memcpy(obs + size_t(r) * od, &tr.obs[size_t(t) * od], sizeof(float) * od);
    std::memcpy(act + size_t(r) * ad, &tr.act[size_t(t) * ad], sizeof(float) * ad);
  }
}

void TeacherBuffer::save(ByteWriter& w) const {
  w.put<uint32_t>(kTeacherTag);
  w.put<int32_t>(obs_dim_);
  w.put<int32_t>(act_dim_);
  w.put<int32_t>(max_);
  w.put<int64_t>(capacity_);
  w.put<int32_t>(trajectories());
  for (const Trajectory& t : traj_) {
    w.put_vector(t.obs);
    w.put_vector(t.act);
    w.put_vector(t.reward);
    w.put_vector(t.next_obs);
    w.put_vector(t.terminal);
    w.put<double>(t.ret);
    w.put<uint8_t>(t.from_agent ? 1 : 0);
  }
}

void TeacherBuffer::load(ByteReader& r) {
  if (r.get<uint32_t>() != kTeacherTag) throw std::runtime_error("teacher buffer: bad tag");
  const int od = r.get<int32_t>(), ad = r.get<int32_t>(), max = r.get<int32_t>();
  const int64_t capacity = r.get<int64_t>();
  if (od != obs_dim_ || ad != act_dim_ || max != max_ || capacity != capacity_)
    throw std::runtime_error("teacher buffer: stored sizes differ from this learner's");
  const int n = r.get<int32_t>();
  if (n < 0 || n > max_) throw std::runtime_error("teacher buffer: trajectory count out of range");
  std::vector<Trajectory> traj(static_cast<size_t>(n));
  int64_t total = 0;
  for (Trajectory& t : traj) {
    t.obs = r.get_vector<float>();
    t.act = r.get_vector<float>();
    t.reward = r.get_vector<float>();
    t.next_obs = r.get_vector<float>();
    t.terminal = r.get_vector<uint8_t>();
    t.ret = r.get<double>();
    t.from_agent = r.get<uint8_t>() != 0;
    const size_t T = t.reward.size();
    if (T < 1 || t.obs.size() != T * od || t.next_obs.size() != T * od || t.act.size() != T * ad ||
        t.terminal.size() != T)
      throw std::runtime_error("teacher buffer: a trajectory has inconsistent sizes");
    total += int64_t(T);
  }
  if (total > capacity_) throw std::runtime_error("teacher buffer: more transitions than capacity");
  traj_ = std::move(traj);
  index();
}

}  // namespace tp
