// The tank capture-the-flag game as a tp::Domain: N independent 1v1 games stepped as one batch.
#pragma once

#include <memory>
#include <string>
#include <vector>

#include "core/domain.h"
#include "core/rng.h"
#include "engine/tank/tank_data.h"
#include "engine/tank/tank_geometry.h"
#include "engine/tank/tank_model.h"

namespace tp::tank {

// Options fixed at construction (config keys; docs/tank.md).
struct TankOptions {
  double reward_scale = 1.0;       // capture reward magnitude (100 = original code)
  bool obs_blue_velocity = false;  // §10.4 extension: 36-value frames
  CollisionMode collision_mode = CollisionMode::kCentreDistance;
  int episode_steps = kDefaultEpisodeSteps;  // default of the per-instance parameter
  bool strict_quirks = true;                 // Q8 stale sides / Q12 skip after bullet removal
  bool opponent = true;                      // default of the per-instance opponent_enabled
  std::string map;                           // map file path; empty = the embedded blocks map
  // Goal access for hindsight relabelling (HER): the observation gains the desired goal, the red
  // flag's home divided by the arena size, and the achieved goal is blue's position, likewise.
  bool flag_goal = false;
};

// Reads and validates every tank key of `config` (unknown keys are reported by make_domain).
TankOptions read_tank_options(const Config& config);

class TankDomain final : public Domain {
 public:
  TankDomain(int n, const TankOptions& options);
  TankDomain(int n, const TankOptions& options, TankModel model);

  const DomainSpec& spec() const override { return spec_; }
  int size() const override { return n_; }
  // A tank instance-step costs about 0.25 us against about 10 us to wake a worker (bench tank:
  // 16 instances ran at 4.2 M env-steps/s on one thread, 1.2 M on two), so ranges hold >= 128.
  int parallel_grain() const override { return 128; }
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
  // Goal access (flag_goal only; spec().goal_dim is 0 otherwise and these write nothing).
  void achieved_goal(int i, float* out) const override;
  void desired_goal(int i, float* out) const override;
  void goal_reward(int n, const float* achieved, const float* desired,
                   float* reward) const override;
  // Distance (px) from the red flag's centre within which blue's touch test picks it up.
  double flag_reach() const;

  // Plain-value access to one instance, for tests, the renderer and snapshots.
  TankSnapshot snapshot(int i) const;
  void restore(int i, const TankSnapshot& s);
  // Writes instance i's current observation (as the last reset/step produced it): the stacked
  // frames, then the desired goal with flag_goal.
  void observation(int i, float* obs) const;
  // The 34 (36) values of the frame for instance i's current state (not stored in the stack).
  void compute_frame(int i, float* frame) const;

  const TankModel& model() const { return model_; }
  const TankOptions& options() const { return opt_; }
  const TankGeometry& geometry() const { return geom_; }
  int frame_size() const { return frame_; }

 private:
  // tank_step.cpp: the reference object pass, one phase at a time over an instance range.
  void step_instance(int i, const float* act, float* reward);
  void command_blue(int i, const float* a);
  void fire(int i, int team);
  void tank_turn(int i, int team, Rng& rng);
  void update_tank(int i, int team);
  void wall_test(int i, int team);
  void sector_block(int i, int team, double px, double py);
  void kill(int i, int team);
  void bullets_turn(int i);
  void pre_roll(int i);
  // tank_controllers.cpp
  void red_decide(int i);
  void red_autopilot(int i);
  void demonstrator(int i, float* act) const;
  // tank_observation.cpp
  void push_frame(int i);
  // tank_domain.cpp: the observation without the goal (what snapshots keep).
  void stacked_frames(int i, float* out) const;

  int n_;
  TankOptions opt_;
  TankModel model_;
  TankGeometry geom_;
  int frame_;
  int obs_dim_;  // kStack * frame_, plus the goal's 2 with flag_goal
  DomainSpec spec_;
  TankData d_;
  std::vector<int32_t> step_reward_;  // capture events of the step being taken (blue - red)
};

std::unique_ptr<Domain> make_tank_domain(int n, const Config& config);

}  // namespace tp::tank
