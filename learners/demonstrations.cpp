// Recording demonstration trajectories and their .npz form (imitation's layout).
#include "learners/demonstrations.h"

#include <cmath>
#include <stdexcept>
#include <utility>

#include "core/npz.h"

namespace tp {

double Demonstrations::checksum() const {
  double s = 0.0;
  for (float v : obs) s += v;
  for (float v : acts) s += v;
  for (float v : rews) s += v;
  for (float v : achieved) s += v;
  for (uint8_t v : terminal) s += v;
  for (int64_t v : start) s += double(v);
  return s;
}

Demonstrations record_demonstrations(VecEnv& env, const std::string& domain, int64_t episodes) {
  struct Open {
    std::vector<float> obs, acts, rews, achieved;
  };
  const int n = env.size(), od = env.obs_dim(), ad = env.act_dim(), gd = env.goal_dim();
  Demonstrations d;
  d.domain = domain;
  d.obs_dim = od, d.act_dim = ad, d.goal_dim = gd;
  d.start.push_back(0);
  env.reset();
  std::vector<Open> open(static_cast<size_t>(n));
  std::vector<float> g(static_cast<size_t>(gd));
  auto begin = [&](int i) {
    open[size_t(i)] = Open{};
    open[size_t(i)].obs.assign(env.obs() + size_t(i) * od, env.obs() + size_t(i + 1) * od);
    if (gd) {
      env.domain().achieved_goal(i, g.data());
      open[size_t(i)].achieved = g;
    }
  };
  for (int i = 0; i < n; ++i) begin(i);
  std::vector<float> act(size_t(n) * ad);
  while (d.trajectories() < episodes) {
    env.demonstrate(act.data());
    env.step(act.data());
    for (int i = 0; i < n && d.trajectories() < episodes; ++i) {
      Open& t = open[size_t(i)];
      t.acts.insert(t.acts.end(), act.begin() + size_t(i) * ad, act.begin() + size_t(i + 1) * ad);
      t.rews.push_back(env.reward()[i]);
      const bool end = env.terminated()[i] || env.truncated()[i];
      const float* next = end ? env.final_obs() : env.obs();
      t.obs.insert(t.obs.end(), next + size_t(i) * od, next + size_t(i + 1) * od);
      if (gd)
        t.achieved.insert(t.achieved.end(), env.achieved_goal() + size_t(i) * gd,
                          env.achieved_goal() + size_t(i + 1) * gd);
      if (!end) continue;
      d.obs.insert(d.obs.end(), t.obs.begin(), t.obs.end());
      d.acts.insert(d.acts.end(), t.acts.begin(), t.acts.end());
      d.rews.insert(d.rews.end(), t.rews.begin(), t.rews.end());
      d.achieved.insert(d.achieved.end(), t.achieved.begin(), t.achieved.end());
      d.terminal.push_back(env.terminated()[i] != 0);
      d.start.push_back(d.steps() + static_cast<int64_t>(t.rews.size()));
      begin(i);
    }
  }
  return d;
}

void write_demonstrations(const Demonstrations& d, const std::string& path) {
  const int rows = static_cast<int>(d.steps() + d.trajectories());
  std::vector<int64_t> indices(d.start.begin() + 1, d.start.end() - (d.start.size() > 1 ? 1 : 0));
  NpzWriter npz;
  npz.add("obs", d.obs, {rows, d.obs_dim});
  npz.add("acts", d.acts, {static_cast<int>(d.steps()), d.act_dim});
  npz.add("rews", d.rews, {static_cast<int>(d.steps())});
  npz.add_bools("terminal", d.terminal, {d.trajectories()});
  npz.add_int64("indices", indices, {static_cast<int>(indices.size())});
  if (d.goal_dim > 0) npz.add("achieved_goals", d.achieved, {rows, d.goal_dim});
  npz.add_text("domain", d.domain);
  npz.write(path);
}

namespace {

void check_finite(const std::vector<float>& v, const std::string& path, const char* name, int w) {
  for (size_t k = 0; k < v.size(); ++k)
    if (!std::isfinite(v[k]))
      throw std::runtime_error(path + ": '" + name + "' holds a non-finite value at row " +
                               std::to_string(k / size_t(w)));
}

Demonstrations from_npz(const NpzReader& z) {
  const std::string& path = z.path();
  auto bad = [&](const std::string& what) { throw std::runtime_error(path + ": " + what); };
  Demonstrations d;
  std::vector<int64_t> os, as, ts, is;
  d.obs = z.floats("obs", &os);
  d.acts = z.floats("acts", &as);
  d.terminal = z.bools("terminal", &ts);
  const std::vector<int64_t> indices = z.integers("indices", &is);
  if (os.size() != 2 || os[1] < 1) bad("'obs' must be 2-D (rows x observation size)");
  if (as.size() != 2 || as[1] < 1)
    bad("'acts' must be 2-D (steps x action size): continuous actions");
  if (ts.size() != 1 || is.size() != 1) bad("'terminal' and 'indices' must be 1-D");
  d.obs_dim = static_cast<int>(os[1]);
  d.act_dim = static_cast<int>(as[1]);
  const int64_t steps = as[0], trajs = ts[0];
  if (trajs < 1) bad("holds no trajectory");
  if (is[0] != trajs - 1)
    bad("'indices' has " + std::to_string(is[0]) + " split points for " + std::to_string(trajs) +
        " trajectories (want " + std::to_string(trajs - 1) + ")");
  if (os[0] != steps + trajs)
    bad("'obs' has " + std::to_string(os[0]) + " rows; " + std::to_string(steps) + " steps in " +
        std::to_string(trajs) + " trajectories need " + std::to_string(steps + trajs) +
        " (each trajectory one observation more than its actions)");
  d.start.push_back(0);
  for (int64_t k : indices) {
    if (k <= d.start.back() || k >= steps)
      bad("'indices' must increase strictly within (0, " + std::to_string(steps) +
          "): every trajectory at least one step");
    d.start.push_back(k);
  }
  d.start.push_back(steps);
  if (steps <= d.start[d.start.size() - 2]) bad("the last trajectory has no step");
  if (z.has("rews")) {
    std::vector<int64_t> rs;
    d.rews = z.floats("rews", &rs);
    if (rs.size() != 1 || rs[0] != steps) bad("'rews' must hold one value per step");
  } else {
    d.rews.assign(size_t(steps), 0.0f);
  }
  if (z.has("achieved_goals")) {
    std::vector<int64_t> gs;
    d.achieved = z.floats("achieved_goals", &gs);
    if (gs.size() != 2 || gs[0] != os[0] || gs[1] < 1)
      bad("'achieved_goals' must have one row per 'obs' row");
    d.goal_dim = static_cast<int>(gs[1]);
    check_finite(d.achieved, path, "achieved_goals", d.goal_dim);
  }
  if (z.has("domain")) d.domain = z.text("domain");
  check_finite(d.obs, path, "obs", d.obs_dim);
  check_finite(d.acts, path, "acts", d.act_dim);
  check_finite(d.rews, path, "rews", 1);
  return d;
}

}  // namespace

Demonstrations read_demonstrations(const std::string& path) {
  return from_npz(NpzReader(path));
}

Demonstrations parse_demonstrations(const std::string& bytes, const std::string& name) {
  return from_npz(NpzReader::parse(bytes, name));
}

void check_demonstrations_fit(const Demonstrations& d, const std::string& path,
                              const std::string& domain, int obs_dim, int act_dim, int goal_dim,
                              bool need_goals) {
  if (!d.domain.empty() && d.domain != domain)
    throw std::runtime_error(path + " holds demonstrations of '" + d.domain + "', the env is '" +
                             domain + "'");
  if (d.obs_dim != obs_dim || d.act_dim != act_dim)
    throw std::runtime_error(path + ": observations/actions of size " + std::to_string(d.obs_dim) +
                             "/" + std::to_string(d.act_dim) + ", the env's are " +
                             std::to_string(obs_dim) + "/" + std::to_string(act_dim));
  if (need_goals && goal_dim > 0 && d.goal_dim != goal_dim)
    throw std::runtime_error(
        path +
        (d.goal_dim == 0 ? std::string(" has no 'achieved_goals'")
                         : ": achieved goals of size " + std::to_string(d.goal_dim)) +
        "; hindsight relabelling on '" + domain + "' needs goals of size " +
        std::to_string(goal_dim) + " beside every observation (taskphase demos writes them)");
}

}  // namespace tp
