// sample_transitions: uniform draws from the ring and the "future" goal substitution.
#include "learners/hindsight.h"

#include <algorithm>
#include <stdexcept>
#include <vector>

namespace tp {

void resize_batch(DdpgBatch& out, int B, int obs_dim, int act_dim) {
  out.B = B;
  out.obs.resize(size_t(B) * obs_dim);
  out.next_obs.resize(size_t(B) * obs_dim);
  out.act.resize(size_t(B) * act_dim);
  out.reward.resize(size_t(B));
  out.terminal.resize(size_t(B));
}

void sample_transitions(const ReplayBuffer& buf, int first, int count, int relabel_k,
                        const GoalRewardFn& reward, Rng& rng, DdpgBatch& out) {
  const ReplayShape& s = buf.shape();
  const int od = s.obs_dim, ad = s.act_dim, gd = s.goal_dim;
  if (count <= 0) return;
  if (buf.size() < 1) throw std::logic_error("sample_transitions: the buffer is empty");
  if (first < 0 || first + count > out.B)
    throw std::logic_error("sample_transitions: rows outside the batch");
  if (relabel_k > 0 && (gd < 1 || !reward))
    throw std::logic_error("sample_transitions: relabelling needs goals and their reward");
  const double future_p = relabel_k > 0 ? 1.0 - 1.0 / (1.0 + relabel_k) : 0.0;
  std::vector<float> achieved(size_t(count) * gd), desired(size_t(count) * gd);
  for (int r = 0; r < count; ++r) {
    const int j = first + r;
    const int64_t i = buf.sample_index(rng);
    float* o = &out.obs[size_t(j) * od];
    float* o2 = &out.next_obs[size_t(j) * od];
    std::copy(buf.obs(i), buf.obs(i) + od, o);
    std::copy(buf.next_obs(i), buf.next_obs(i) + od, o2);
    std::copy(buf.act(i), buf.act(i) + ad, &out.act[size_t(j) * ad]);
    out.reward[size_t(j)] = buf.reward(i);
    out.terminal[size_t(j)] = buf.terminal(i) ? 1 : 0;
    if (gd == 0 || !reward) continue;
    // Both draws are made for every row, so the stream's position does not depend on the data.
    const double u = rng.uniform();
    const int64_t k = rng.uniform_int(0, buf.left(i));
    if (u < future_p) {
      const float* g = buf.achieved(buf.later(i, k));
      std::copy(g, g + gd, o + od - gd);
      std::copy(g, g + gd, o2 + od - gd);
    }
    std::copy(buf.achieved(i), buf.achieved(i) + gd, &achieved[size_t(r) * gd]);
    std::copy(o + od - gd, o + od, &desired[size_t(r) * gd]);
  }
  if (gd > 0 && reward) reward(count, achieved.data(), desired.data(), &out.reward[size_t(first)]);
}

}  // namespace tp
