// The pick-and-place, slide and reach domains: N instances in Bullet worlds behind the tp::Domain
// interface.
#pragma once

#include <memory>
#include <vector>

#include "core/domain.h"
#include "core/rng.h"
#include "engine/arm/arm_demonstrators.h"
#include "engine/arm/arm_model.h"
#include "engine/arm/arm_world.h"

namespace tp::arm {

// Every task has this layout; reach leaves the object's entries at zero (docs/arm.md).
constexpr int kObsDim = 25;     // the original observation (spec §4.1)
constexpr int kPolicyDim = 28;  // observation followed by the desired goal (spec §4.2)
constexpr int kActDim = 4;

enum class RewardMode { kPlusOne, kOriginal, kDense };

// Options of one domain, read from the user's config.
struct ArmOptions {
  RewardMode reward_mode = RewardMode::kPlusOne;
  double distance_threshold = 0.05;
  int max_steps = 50;
  Demonstrator demonstrator = Demonstrator::kThreeBranch;
  FrictionCombine friction = FrictionCombine::kMax;
  bool end_on_fall = true;
  // Instances [jK, (j+1)K) share Bullet world j (K = instances_per_world); see docs/arm.md.
  int instances_per_world = 1;
};

// Per-instance data in struct-of-arrays form ([N x k] rows), refreshed after every reset/step.
struct ArmInstances {
  std::vector<float> grip, grip_vel, obj, obj_quat, obj_vel, obj_ang_vel;  // x3 (quat: x4 w,x,y,z)
  std::vector<float> finger_q, finger_qd;                                  // x2 (right, left)
  std::vector<float> goal;                                                 // x3
  std::vector<float> policy_obs;                                           // x28
  std::vector<int32_t> steps, max_steps;
  std::vector<uint8_t> success_any, ended;
  std::vector<double> distance, reward_sum;
  std::vector<DemoMemory> demo;
};

class ArmDomain final : public Domain {
 public:
  ArmDomain(const std::string& name, int n, ArmModel model, const ArmOptions& options);
  ~ArmDomain() override;

  const DomainSpec& spec() const override { return spec_; }
  int size() const override { return n_; }
  // A world is stepped as a whole, so the batch never splits one across threads.
  int chunk() const override { return options_.instances_per_world; }
  void reset(int i, uint64_t seed, float* obs) override;
  void step(int begin, int end, const float* act, float* obs, float* reward, uint8_t* terminated,
            uint8_t* truncated) override;
  void demonstrate(int begin, int end, float* act) override;
  void episode_info(int i, double* out) const override;
  void set_param(int i, const std::string& key, double value) override;
  double get_param(int i, const std::string& key) const override;
  std::vector<std::string> param_names() const override;
  std::vector<uint8_t> get_state(int i) const override;
  void set_state(int i, const std::vector<uint8_t>& state) override;
  void achieved_goal(int i, float* out) const override;
  void desired_goal(int i, float* out) const override;
  void goal_reward(int n, const float* achieved, const float* desired,
                   float* reward) const override;

  const ArmModel& model() const { return model_; }
  const ArmOptions& options() const { return options_; }
  const ArmInstances& instances() const { return inst_; }
  // Measured after settling the scene (spec §7.1): where episodes start and the object rest height
  // (reach: the parked object's, on the floor).
  const Vec3& initial_grip() const { return initial_grip_; }
  double height_offset() const { return height_offset_; }
  // Overwrites instance i's state directly (tests, constructed scenes); refreshes its readout.
  void set_object_pose(int i, const Vec3& pos, const std::array<double, 4>& quat_wxyz,
                       const Vec3& lin_vel, const Vec3& ang_vel);
  void set_goal(int i, const Vec3& goal);

 private:
  void refresh(int i);
  ArmWorld& world_of(int i) const { return *worlds_[i / options_.instances_per_world]; }
  int slot_of(int i) const { return i % options_.instances_per_world; }
  float reward_of(double d) const;
  // Reach's achieved goal is the grip point, the object tasks' the object.
  bool reach() const { return model_.task == Task::kReach; }

  DomainSpec spec_;
  int n_;
  ArmModel model_;
  ArmOptions options_;
  std::unique_ptr<ArmShapes> shapes_;
  std::vector<std::unique_ptr<ArmWorld>> worlds_;
  WorldState settled_{};
  std::vector<WorldState> backup_;  // state at the start of the current step (divergence restore)
  Vec3 initial_grip_{};
  double height_offset_ = 0.0;
  ArmInstances inst_;
};

// Registry factories: read and validate the domain options from config.
std::unique_ptr<Domain> make_pickplace_domain(int n, const Config& config);
std::unique_ptr<Domain> make_slide_domain(int n, const Config& config);
std::unique_ptr<Domain> make_reach_domain(int n, const Config& config);

}  // namespace tp::arm
