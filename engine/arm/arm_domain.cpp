// The arm domains' episode logic: sampling, observation, reward, divergence rule and snapshots.
#include "engine/arm/arm_domain.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

namespace tp::arm {
namespace {

// Euler angles of a local-to-world rotation matrix in the original's convention (spec §4.3).
void euler_from_matrix(const std::array<double, 9>& m, double* out) {
  auto M = [&](int r, int c) { return m[3 * r + c]; };
  const double eps = std::numeric_limits<double>::epsilon();
  const double cy = std::sqrt(M(2, 2) * M(2, 2) + M(1, 2) * M(1, 2));
  if (cy > 4 * eps) {
    out[0] = -std::atan2(M(1, 2), M(2, 2));
    out[1] = -std::atan2(-M(0, 2), cy);
    out[2] = -std::atan2(M(0, 1), M(0, 0));
  } else {
    out[0] = 0.0;
    out[1] = -std::atan2(-M(0, 2), cy);
    out[2] = -std::atan2(-M(1, 0), M(1, 1));
  }
}

// Actions arrive unchecked: NaN becomes 0, then everything (including +-Inf) is clipped to [-1, 1].
std::array<float, 4> sanitize(const float* a) {
  std::array<float, 4> out;
  for (int k = 0; k < 4; ++k) {
    const float v = std::isnan(a[k]) ? 0.0f : a[k];
    out[k] = std::clamp(v, -1.0f, 1.0f);
  }
  return out;
}

// Minimal byte writer/reader for snapshots (fixed layout, host byte order).
struct Bytes {
  std::vector<uint8_t>& out;
  template <class T>
  void put(const T& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(&v);
    out.insert(out.end(), p, p + sizeof(T));
  }
};
struct Cursor {
  const std::vector<uint8_t>& in;
  size_t pos = 0;
  template <class T>
  T get() {
    if (pos + sizeof(T) > in.size()) throw ConfigError("arm snapshot is truncated");
    T v;
    std::memcpy(&v, in.data() + pos, sizeof(T));
    pos += sizeof(T);
    return v;
  }
};
constexpr uint32_t kSnapshotMagic = 0x41524D31;  // "ARM1"
// Default layout: from this many instances on, kInstancesPerSharedWorld instances per world.
constexpr int kSharedWorldsFrom = 128;
constexpr int kInstancesPerSharedWorld = 8;

}  // namespace

ArmDomain::ArmDomain(const std::string& name, int n, ArmModel model, const ArmOptions& options)
    : n_(n), model_(std::move(model)), options_(options) {
  // Reach's object rests on the floor by design: the fall rule would end every episode.
  if (reach()) options_.end_on_fall = false;
  const float inf = std::numeric_limits<float>::infinity();
  spec_.name = name;
  spec_.observation = {
      {kPolicyDim}, std::vector<float>(kPolicyDim, -inf), std::vector<float>(kPolicyDim, inf)};
  spec_.action = {{kActDim}, std::vector<float>(kActDim, -1.0f), std::vector<float>(kActDim, 1.0f)};
  spec_.max_episode_steps = options_.max_steps;
  // Deterministic demonstrators, no random injection, behaviour log-probability 0 (phasing §2.3).
  spec_.demo_random_prob = 0.0;
  spec_.demo_density = 1.0;
  spec_.random_density = 0.5;
  spec_.episode_keys = {"success", "success_any", "final_distance", "mean_reward"};
  spec_.goal_dim = 3;

  shapes_ = std::make_unique<ArmShapes>(model_);
  const int k = options_.instances_per_world;
  worlds_.reserve((n + k - 1) / k);
  for (int first = 0; first < n; first += k) {
    worlds_.push_back(
        std::make_unique<ArmWorld>(model_, *shapes_, options_.friction, std::min(k, n - first)));
  }
  // One-time setup (spec §7.1): settle the scene, then measure where episodes start.
  ArmWorld& first = *worlds_[0];
  first.place_gripper(0, model_.gripper_start);
  // Reach parks the object on the floor for good (the world always holds one); put there rather
  // than dropped from the table's height, it is at rest in the settled state.
  if (reach()) {
    first.place_object(0, model_.object_settle_xy[0], model_.object_settle_xy[1],
                       model_.floor_z + model_.object_half[2]);
  }
  first.hold(0);
  first.run(200);
  first.save(0, settled_);
  const WorldReadout r = first.read(0);
  initial_grip_ = r.grip;
  height_offset_ = r.obj[2];
  backup_.resize(n);
  // Every world reaches its largest contact arrays and runs one step before use, so no real step
  // allocates (tested).
  for (auto& w : worlds_) {
    w->reserve_contact_capacity();
    for (int s = 0; s < w->slots(); ++s) {
      w->load(s, settled_);
      w->command(s, {0, 0, 0, 0});
    }
    w->run(model_.substeps);
    for (int s = 0; s < w->slots(); ++s) w->load(s, settled_);
  }

  auto rows = [n](std::vector<float>& v, int k) { v.assign(static_cast<size_t>(n) * k, 0.0f); };
  rows(inst_.grip, 3);
  rows(inst_.grip_vel, 3);
  rows(inst_.obj, 3);
  rows(inst_.obj_quat, 4);
  rows(inst_.obj_vel, 3);
  rows(inst_.obj_ang_vel, 3);
  rows(inst_.finger_q, 2);
  rows(inst_.finger_qd, 2);
  rows(inst_.goal, 3);
  rows(inst_.policy_obs, kPolicyDim);
  inst_.steps.assign(n, 0);
  inst_.max_steps.assign(n, options_.max_steps);
  inst_.success_any.assign(n, 0);
  inst_.ended.assign(n, 0);
  inst_.distance.assign(n, 0.0);
  inst_.reward_sum.assign(n, 0.0);
  inst_.demo.assign(n, DemoMemory{});
  std::vector<float> scratch(static_cast<size_t>(n) * kPolicyDim);
  for (int i = 0; i < n; ++i) reset(i, derive_seed(0, static_cast<uint64_t>(i)), scratch.data());
}

ArmDomain::~ArmDomain() = default;

void ArmDomain::reset(int i, uint64_t seed, float* obs) {
  const ArmModel& m = model_;
  Rng rng(seed);
  ArmWorld& w = world_of(i);
  const int slot = slot_of(i);
  w.load(slot, settled_);
  if (!reach()) {
    // Object xy: uniform in the square around the gripper, outside the exclusion disc (spec §7.2).
    double ox = 0.0, oy = 0.0;
    do {
      ox = rng.uniform(-m.object_range, m.object_range);
      oy = rng.uniform(-m.object_range, m.object_range);
    } while (std::sqrt(ox * ox + oy * oy) < m.min_object_distance);
    w.place_object(slot, initial_grip_[0] + ox, initial_grip_[1] + oy, height_offset_);
  }
  double g[3];
  for (int k = 0; k < 3; ++k) {
    g[k] = initial_grip_[k] + rng.uniform(-m.target_range, m.target_range) + m.target_offset[k];
  }
  // The object tasks' goals start on the table; reach's keeps its sampled height (FetchReach's
  // goal is anywhere in the box around the initial grip).
  if (!reach()) g[2] = height_offset_;
  if (m.task == Task::kPickAndPlace && rng.uniform() < m.goal_air_prob) {
    g[2] += rng.uniform(0.0, m.goal_air_max);
  }
  for (int k = 0; k < 3; ++k) inst_.goal[3 * i + k] = static_cast<float>(g[k]);
  inst_.steps[i] = 0;
  inst_.success_any[i] = 0;
  inst_.ended[i] = 0;
  inst_.reward_sum[i] = 0.0;
  inst_.demo[i] = DemoMemory{};
  refresh(i);
  std::memcpy(obs + static_cast<size_t>(i) * kPolicyDim, &inst_.policy_obs[i * kPolicyDim],
              kPolicyDim * sizeof(float));
}

void ArmDomain::refresh(int i) {
  const WorldReadout r = world_of(i).read(slot_of(i));
  const double dt = model_.physics_dt * model_.substeps;
  auto put3 = [i](std::vector<float>& v, const std::array<double, 3>& x) {
    for (int k = 0; k < 3; ++k) v[3 * i + k] = static_cast<float>(x[k]);
  };
  put3(inst_.grip, r.grip);
  put3(inst_.grip_vel, r.grip_vel);
  put3(inst_.obj, r.obj);
  put3(inst_.obj_vel, r.obj_vel);
  put3(inst_.obj_ang_vel, r.obj_ang_vel);
  for (int k = 0; k < 4; ++k) inst_.obj_quat[4 * i + k] = static_cast<float>(r.obj_quat[k]);
  for (int k = 0; k < 2; ++k) {
    inst_.finger_q[2 * i + k] = static_cast<float>(r.finger_q[k]);
    inst_.finger_qd[2 * i + k] = static_cast<float>(r.finger_qd[k]);
  }
  double o[kPolicyDim];
  double euler[3];
  euler_from_matrix(r.obj_rot, euler);
  for (int k = 0; k < 3; ++k) {
    o[k] = r.grip[k];
    o[3 + k] = r.obj[k];
    o[6 + k] = r.obj[k] - r.grip[k];
    o[11 + k] = euler[k];
    o[14 + k] = (r.obj_vel[k] - r.grip_vel[k]) * dt;
    o[17 + k] = r.obj_ang_vel[k] * dt;
    o[20 + k] = r.grip_vel[k] * dt;
    o[25 + k] = inst_.goal[3 * i + k];
  }
  o[9] = r.finger_q[0];
  o[10] = r.finger_q[1];
  o[23] = r.finger_qd[0] * dt;
  o[24] = r.finger_qd[1] * dt;
  if (reach()) {
    // The parked object is not part of the task: its entries are exact zeros, so reach keeps the
    // object tasks' layout and everything that reads it (learners, AIRL, scripts) works unchanged.
    for (int k = 3; k < 9; ++k) o[k] = 0.0;
    for (int k = 11; k < 20; ++k) o[k] = 0.0;
  }
  float* row = &inst_.policy_obs[static_cast<size_t>(i) * kPolicyDim];
  for (int k = 0; k < kPolicyDim; ++k) row[k] = static_cast<float>(o[k]);
  const int achieved = reach() ? 0 : 3;  // grip point or object, in the row
  double d2 = 0.0;
  for (int k = 0; k < 3; ++k) {
    const double e = static_cast<double>(row[achieved + k]) - row[25 + k];
    d2 += e * e;
  }
  inst_.distance[i] = std::sqrt(d2);
}

float ArmDomain::reward_of(double d) const {
  switch (options_.reward_mode) {
    case RewardMode::kPlusOne:
      return d <= options_.distance_threshold ? 1.0f : 0.0f;
    case RewardMode::kOriginal:
      return d > options_.distance_threshold ? -1.0f : 0.0f;
    case RewardMode::kDense:
      return static_cast<float>(-d);
  }
  return 0.0f;
}

void ArmDomain::step(int begin, int end, const float* act, float* obs, float* reward,
                     uint8_t* terminated, uint8_t* truncated) {
  const ArmModel& m = model_;
  const int k = options_.instances_per_world;
  for (int first = begin - begin % k; first < end; first += k) {
    ArmWorld& w = *worlds_[first / k];
    const int slots = w.slots();
    // A world only steps as a whole. Instances of it outside [begin, end) (a range not aligned to
    // chunk()) are stepped along and put back afterwards; slots never influence each other, so
    // neither they nor the stepped ones notice.
    for (int s = 0; s < slots; ++s) {
      const int i = first + s;
      w.save(s, backup_[i]);
      if (i >= begin && i < end) w.command(s, sanitize(act + static_cast<size_t>(i) * kActDim));
    }
    w.run(m.substeps);
    for (int s = 0; s < slots; ++s) {
      const int i = first + s;
      if (i < begin || i >= end) {
        w.load(s, backup_[i]);
        continue;
      }
      // Divergence rule (docs/arm.md): a non-finite state is rolled back to the step's start; a
      // popping object (speed above max_object_speed) or one that left the table ends the episode.
      bool diverged = false;
      if (!w.finite(s)) {
        w.load(s, backup_[i]);
        if (!w.finite(s)) w.load(s, settled_);
        diverged = true;
      } else {
        const WorldReadout r = w.read(s);
        const double speed = std::sqrt(r.obj_vel[0] * r.obj_vel[0] + r.obj_vel[1] * r.obj_vel[1] +
                                       r.obj_vel[2] * r.obj_vel[2]);
        if (speed > m.max_object_speed) diverged = true;
        if (options_.end_on_fall && r.obj[2] < m.table_top() - m.fall_margin) diverged = true;
      }
      refresh(i);
      const double d = inst_.distance[i];
      const float rew = reward_of(d);
      inst_.steps[i] += 1;
      inst_.reward_sum[i] += rew;
      if (d < options_.distance_threshold) inst_.success_any[i] = 1;
      const bool time_up = inst_.steps[i] >= inst_.max_steps[i];
      inst_.ended[i] = (diverged || time_up) ? 1 : 0;
      reward[i] = rew;
      terminated[i] = diverged ? 1 : 0;
      truncated[i] = (!diverged && time_up) ? 1 : 0;
      std::memcpy(obs + static_cast<size_t>(i) * kPolicyDim, &inst_.policy_obs[i * kPolicyDim],
                  kPolicyDim * sizeof(float));
    }
  }
}

void ArmDomain::demonstrate(int begin, int end, float* act) {
  for (int i = begin; i < end; ++i) {
    demonstrator_action(options_.demonstrator,
                        &inst_.policy_obs[static_cast<size_t>(i) * kPolicyDim], inst_.demo[i],
                        act + static_cast<size_t>(i) * kActDim);
  }
}

void ArmDomain::episode_info(int i, double* out) const {
  out[0] = inst_.distance[i] < options_.distance_threshold ? 1.0 : 0.0;
  out[1] = inst_.success_any[i];
  out[2] = inst_.distance[i];
  out[3] = inst_.steps[i] > 0 ? inst_.reward_sum[i] / inst_.steps[i] : 0.0;
}

void ArmDomain::set_param(int i, const std::string& key, double value) {
  if (i < 0 || i >= n_) throw ConfigError("instance " + std::to_string(i) + " out of range");
  if (key == "max_steps") {
    if (!(value >= 1 && value <= 100000) || value != std::floor(value)) {
      throw ConfigError("param 'max_steps' must be an integer in [1, 100000]");
    }
    inst_.max_steps[i] = static_cast<int32_t>(value);
    return;
  }
  throw ConfigError("unknown param '" + key + "' for domain " + spec_.name +
                    "; known params: max_steps");
}

double ArmDomain::get_param(int i, const std::string& key) const {
  if (i < 0 || i >= n_) throw ConfigError("instance " + std::to_string(i) + " out of range");
  if (key == "max_steps") return inst_.max_steps[i];
  throw ConfigError("unknown param '" + key + "' for domain " + spec_.name +
                    "; known params: max_steps");
}

std::vector<std::string> ArmDomain::param_names() const {
  return {"max_steps"};
}

std::vector<uint8_t> ArmDomain::get_state(int i) const {
  std::vector<uint8_t> out;
  Bytes b{out};
  WorldState ws{};
  const ArmWorld& w = world_of(i);
  w.save(slot_of(i), ws);
  b.put(kSnapshotMagic);
  b.put(static_cast<uint32_t>(w.body_count()));
  for (int k = 0; k < w.body_count(); ++k) b.put(ws.bodies[k]);
  for (int k = 0; k < 3; ++k) b.put(inst_.goal[3 * i + k]);
  b.put(inst_.steps[i]);
  b.put(inst_.max_steps[i]);
  b.put(inst_.success_any[i]);
  b.put(inst_.ended[i]);
  b.put(inst_.reward_sum[i]);
  b.put(inst_.demo[i]);
  return out;
}

void ArmDomain::set_state(int i, const std::vector<uint8_t>& state) {
  Cursor c{state};
  if (c.get<uint32_t>() != kSnapshotMagic) throw ConfigError("not an arm snapshot");
  const uint32_t bodies = c.get<uint32_t>();
  if (static_cast<int>(bodies) != world_of(i).body_count()) {
    throw ConfigError("arm snapshot is for the other task (body count differs)");
  }
  // Read everything before touching the instance, so a bad snapshot changes nothing.
  WorldState ws{};
  for (uint32_t k = 0; k < bodies; ++k) ws.bodies[k] = c.get<BodyState>();
  float goal[3];
  for (float& g : goal) g = c.get<float>();
  const auto steps = c.get<int32_t>();
  const auto max_steps = c.get<int32_t>();
  const auto success_any = c.get<uint8_t>();
  const auto ended = c.get<uint8_t>();
  const auto reward_sum = c.get<double>();
  const auto demo = c.get<DemoMemory>();
  if (c.pos != state.size()) throw ConfigError("arm snapshot has trailing bytes");
  auto finite = [](const float* v, size_t count) {
    for (size_t k = 0; k < count; ++k) {
      if (!std::isfinite(v[k])) return false;
    }
    return true;
  };
  for (uint32_t k = 0; k < bodies; ++k) {
    const BodyState& s = ws.bodies[k];
    if (!finite(s.basis.data(), 9) || !finite(s.origin.data(), 3) || !finite(s.lin_vel.data(), 3) ||
        !finite(s.ang_vel.data(), 3) || !finite(s.interp_lin_vel.data(), 3) ||
        !finite(s.interp_ang_vel.data(), 3)) {
      throw ConfigError("arm snapshot holds a non-finite body state");
    }
  }
  if (!finite(goal, 3) || steps < 0 || max_steps < 1 || demo.phase < 0 || demo.phase > 3 ||
      !std::isfinite(reward_sum)) {
    throw ConfigError("arm snapshot holds invalid episode data");
  }
  world_of(i).load(slot_of(i), ws);
  for (int k = 0; k < 3; ++k) inst_.goal[3 * i + k] = goal[k];
  inst_.steps[i] = steps;
  inst_.max_steps[i] = max_steps;
  inst_.success_any[i] = success_any;
  inst_.ended[i] = ended;
  inst_.reward_sum[i] = reward_sum;
  inst_.demo[i] = demo;
  refresh(i);
}

void ArmDomain::achieved_goal(int i, float* out) const {
  const std::vector<float>& source = reach() ? inst_.grip : inst_.obj;
  for (int k = 0; k < 3; ++k) out[k] = source[3 * i + k];
}

void ArmDomain::desired_goal(int i, float* out) const {
  for (int k = 0; k < 3; ++k) out[k] = inst_.goal[3 * i + k];
}

void ArmDomain::goal_reward(int n, const float* achieved, const float* desired,
                            float* reward) const {
  for (int j = 0; j < n; ++j) {
    double d2 = 0.0;
    for (int k = 0; k < 3; ++k) {
      const double e = static_cast<double>(achieved[3 * j + k]) - desired[3 * j + k];
      d2 += e * e;
    }
    reward[j] = reward_of(std::sqrt(d2));
  }
}

void ArmDomain::set_object_pose(int i, const Vec3& pos, const std::array<double, 4>& q,
                                const Vec3& lin_vel, const Vec3& ang_vel) {
  WorldState ws{};
  world_of(i).save(slot_of(i), ws);
  BodyState& s = ws.bodies[1];
  const double w = q[0], x = q[1], y = q[2], z = q[3];
  const double n2 = w * w + x * x + y * y + z * z;
  const double k = n2 > 0 ? 2.0 / n2 : 0.0;
  const double rot[9] = {1 - k * (y * y + z * z), k * (x * y - w * z),     k * (x * z + w * y),
                         k * (x * y + w * z),     1 - k * (x * x + z * z), k * (y * z - w * x),
                         k * (x * z - w * y),     k * (y * z + w * x),     1 - k * (x * x + y * y)};
  for (int j = 0; j < 9; ++j) s.basis[j] = static_cast<float>(rot[j]);
  for (int j = 0; j < 3; ++j) {
    s.origin[j] = static_cast<float>(pos[j]);
    s.lin_vel[j] = s.interp_lin_vel[j] = static_cast<float>(lin_vel[j]);
    s.ang_vel[j] = s.interp_ang_vel[j] = static_cast<float>(ang_vel[j]);
  }
  world_of(i).load(slot_of(i), ws);
  refresh(i);
}

void ArmDomain::set_goal(int i, const Vec3& goal) {
  for (int k = 0; k < 3; ++k) inst_.goal[3 * i + k] = static_cast<float>(goal[k]);
  refresh(i);
}

namespace {

std::unique_ptr<Domain> make_arm(const std::string& name, Task task, int n, const Config& config) {
  const std::string file = config.text("model_file", "");
  ArmModel model = file.empty() ? default_arm_model(task) : load_arm_model(file);
  if (model.task != task) {
    throw ConfigError("config key 'model_file': '" + file + "' describes another arm task");
  }
  ArmOptions o;
  // Reach is the reference check against gym's FetchReach, whose returns are of the -1/0 reward;
  // the object tasks keep the paper's +1/0.
  const std::string mode =
      config.choice("reward_mode", task == Task::kReach ? "original" : "plus_one",
                    {"plus_one", "original", "dense"});
  o.reward_mode = mode == "original" ? RewardMode::kOriginal
                  : mode == "dense"  ? RewardMode::kDense
                                     : RewardMode::kPlusOne;
  o.distance_threshold = config.number("distance_threshold", 0.05, 1e-4, 1.0);
  o.max_steps = static_cast<int>(config.integer("max_steps", model.max_steps, 1, 100000));
  if (task == Task::kPickAndPlace) {
    const std::string d =
        config.choice("demonstrator", "three_branch", {"three_branch", "four_phase"});
    o.demonstrator = d == "four_phase" ? Demonstrator::kFourPhase : Demonstrator::kThreeBranch;
  } else if (task == Task::kSlide) {
    const std::string d = config.choice("demonstrator", "push", {"push", "push_reward"});
    o.demonstrator = d == "push_reward" ? Demonstrator::kSlidePushReward : Demonstrator::kSlidePush;
  } else {
    config.choice("demonstrator", "straight", {"straight"});
    o.demonstrator = Demonstrator::kReachStraight;
  }
  o.friction = config.choice("friction_combine", "max", {"max", "product"}) == "product"
                   ? FrictionCombine::kProduct
                   : FrictionCombine::kMax;
  // Keys about the object are not offered by reach (an unknown key is an error).
  if (task != Task::kReach) o.end_on_fall = config.flag("end_on_fall", true);
  model.workspace_max[0] =
      config.number("reach_x_max", model.workspace_max[0], model.workspace_min[0], 10.0);
  if (!config.flag("gripper_sag", true)) model.gripper_sag_accel = 0.0;
  // `fast`: 10 substeps of 4 ms and 4 solver iterations instead of the original's 20 of 2 ms. The
  // calibration checks still pass and the scripts keep their success (docs/arm.md), for about twice
  // the speed; `faithful` keeps the model file's timing.
  if (config.choice("physics", "faithful", {"faithful", "fast"}) == "fast") {
    model.physics_dt = 0.004;
    model.substeps = 10;
    model.solver_iterations = 4;
  }
  model.solver_iterations =
      static_cast<int>(config.integer("solver_iterations", model.solver_iterations, 1, 1000));
  if (task != Task::kReach) {
    model.gripper_object_restitution =
        config.number("gripper_object_restitution", model.gripper_object_restitution, 0.0, 1.0);
  }
  // Several instances per world are about 4% faster and bit-identical (docs/arm.md); small
  // batches keep one world per instance so they still split into many chunks across threads.
  const int64_t per_world = n >= kSharedWorldsFrom ? kInstancesPerSharedWorld : 1;
  o.instances_per_world =
      static_cast<int>(config.integer("instances_per_world", per_world, 1, 1024));
  return std::make_unique<ArmDomain>(name, n, std::move(model), o);
}

}  // namespace

std::unique_ptr<Domain> make_pickplace_domain(int n, const Config& config) {
  return make_arm("pickplace", Task::kPickAndPlace, n, config);
}

std::unique_ptr<Domain> make_slide_domain(int n, const Config& config) {
  return make_arm("slide", Task::kSlide, n, config);
}

std::unique_ptr<Domain> make_reach_domain(int n, const Config& config) {
  return make_arm("reach", Task::kReach, n, config);
}

}  // namespace tp::arm
