// TankDomain plumbing: options, spaces, reset, parameters, episode statistics and snapshots.
#include "engine/tank/tank_domain.h"

#include <cmath>
#include <cstring>
#include <stdexcept>

#include "engine/tank/tank_math.h"

namespace tp::tank {
namespace {

constexpr uint32_t kStateMagic = 0x4B4E4154;  // "TANK"
constexpr uint32_t kStateVersion = 1;

const std::vector<std::string> kEpisodeKeys = {
    "blue_captures", "red_captures", "blue_deaths", "red_deaths", "score",
    "blue_pickups",  "red_pickups",  "blue_shots",  "red_shots",  "steps"};

const std::vector<std::string> kParams = {"opponent_enabled", "opponent_fire", "episode_steps"};

}  // namespace

TankOptions read_tank_options(const Config& c) {
  TankOptions o;
  o.reward_scale = c.number("reward_scale", 1.0, 0.0, 1e6);
  o.obs_blue_velocity = c.flag("obs_blue_velocity", false);
  o.collision_mode =
      parse_collision_mode(c.choice("collision_mode", "centre_distance",
                                    {"centre_distance", "box2d_circles", "box2d_true_shapes"}));
  o.episode_steps = static_cast<int>(c.integer("episode_steps", kDefaultEpisodeSteps, 1, 10000000));
  o.strict_quirks = c.flag("strict_quirks", true);
  o.opponent = c.flag("opponent", true);
  o.map = c.text("map", "");
  o.flag_goal = c.flag("flag_goal", false);
  if (o.flag_goal && o.collision_mode == CollisionMode::kBox2dTrueShapes) {
    // There the pickup is the overlap of blue's rotated box with the flag square, which depends
    // on blue's heading: no function of two positions gives the game's own pickup.
    throw ConfigError(
        "tank: flag_goal = true needs a round pickup rule (collision_mode centre_distance or "
        "box2d_circles); with box2d_true_shapes the pickup depends on blue's heading, which the "
        "goal does not hold");
  }
  return o;
}

void TankData::allocate(int n, int frame) {
#define TP_RESIZE_TANK(type, name) tank[k].name.assign(n, type{});
  for (int k = 0; k < 2; ++k) {
    TP_TANK_FIELDS(TP_RESIZE_TANK)
    flag_x[k].assign(n, 0.0);
    flag_y[k].assign(n, 0.0);
    flag_carrier[k].assign(n, kNoCarrier);
  }
#undef TP_RESIZE_TANK
#define TP_RESIZE_BULLET(type, name) \
  bullet.name.assign(static_cast<size_t>(n) * kMaxBullets, type{});
  TP_BULLET_FIELDS(TP_RESIZE_BULLET)
#undef TP_RESIZE_BULLET
#define TP_RESIZE_INSTANCE(type, name) name.assign(n, type{});
  TP_INSTANCE_FIELDS(TP_RESIZE_INSTANCE)
#undef TP_RESIZE_INSTANCE
  frames.assign(static_cast<size_t>(n) * kStack * frame, 0.0f);
  frame_head.assign(n, 0);
}

TankDomain::TankDomain(int n, const TankOptions& options)
    : TankDomain(n, options,
                 options.map.empty() ? parse_map(default_map_text(), "blocks_1v1 (embedded)")
                                     : load_map_file(options.map)) {}

TankDomain::TankDomain(int n, const TankOptions& options, TankModel model)
    : n_(n), opt_(options), model_(std::move(model)), geom_(options.collision_mode) {
  if (n < 1) throw ConfigError("tank: instance count must be >= 1");
  frame_ = model_.frame_size() + (opt_.obs_blue_velocity ? 2 : 0);
  obs_dim_ = kStack * frame_ + (opt_.flag_goal ? 2 : 0);
  spec_.name = "tank";
  const int dim = obs_dim_;
  spec_.observation.shape = {dim};
  spec_.observation.low.assign(dim, 0.0f);
  spec_.observation.high.assign(dim, 1.0f);
  // Distances can exceed 1 slightly when a tank is parked at (-50, -50) (spec §10.1).
  for (int s = 0; s < kStack; ++s) {
    for (int k = 10; k < model_.frame_size(); k += 3) {
      spec_.observation.high[s * frame_ + k] = spec_.observation.high[s * frame_ + k + 1] =
          static_cast<float>((model_.arena_w + 50.0) / model_.arena_w);
    }
  }
  spec_.action.shape = {3};
  spec_.action.low.assign(3, -1.0f);
  spec_.action.high.assign(3, 1.0f);
  spec_.max_episode_steps = opt_.episode_steps;
  spec_.demo_random_prob = 0.2;
  spec_.demo_density = 0.8;
  spec_.random_density = 0.1;
  spec_.episode_keys = kEpisodeKeys;
  spec_.idle_action = {-1.0f, 0.0f, -1.0f};
  if (opt_.flag_goal) {
    spec_.goal_dim = 2;
    // Relabelling writes achieved goals here: blue's position, which is the parking spot
    // (-50, -50) while it is dead; alive it stays inside the arena.
    spec_.observation.low[dim - 2] = static_cast<float>(kDeadX / model_.arena_w);
    spec_.observation.low[dim - 1] = static_cast<float>(kDeadY / model_.arena_h);
  }
  d_.allocate(n, frame_);
  step_reward_.assign(n, 0);
  for (int i = 0; i < n; ++i) {
    d_.episode_steps[i] = opt_.episode_steps;
    d_.opponent_on[i] = opt_.opponent ? 1 : 0;
    d_.opponent_fire[i] = 1;
    reset(i, static_cast<uint64_t>(i), nullptr);
  }
}

void TankDomain::reset(int i, uint64_t seed, float* obs) {
  Rng rng(seed);
  // Draw order of the reference: blue's heading, then red's, both from 0..360 inclusive (Q3).
  const double h[2] = {static_cast<double>(rng.uniform_int(0, 360)),
                       static_cast<double>(rng.uniform_int(0, 360))};
  d_.rng_key[i] = rng.key;
  d_.rng_counter[i] = rng.counter;
  d_.t[i] = 0;
  for (int k = 0; k < 2; ++k) {
    TankArrays& T = d_.tank[k];
    T.x[i] = model_.spawn[k].x;
    T.y[i] = model_.spawn[k].y;
    // The reference rotates (1, 0) by the drawn angle and stores round(angle % 360, 2).
    T.heading[i] = py_mod(h[k], 360.0);
    T.dir_x[i] = 1.0;
    T.dir_y[i] = 0.0;
    rotate_like_reference(T.dir_x[i], T.dir_y[i], h[k]);
    T.speed[i] = kTankMaxSpeed;  // Q2: new tanks start at full speed for the pre-roll
    T.turn[i] = 0.0;
    T.box_x[i] = T.x[i];
    T.box_y[i] = T.y[i];
    T.applied_speed[i] = 0.0;
    T.applied_turn[i] = 0.0;
    T.dest_x[i] = model_.spawn[k].x;
    T.dest_y[i] = model_.spawn[k].y;
    T.reload[i] = T.ghost_counter[i] = T.death_step[i] = 0;
    T.captures[i] = T.deaths[i] = T.pickups[i] = T.shots[i] = 0;
    T.dead[i] = T.ghost[i] = T.block[i] = T.carrying[i] = T.dest_blue[i] = 0;
    d_.flag_x[k][i] = model_.flag_home[k].centre.x;
    d_.flag_y[k][i] = model_.flag_home[k].centre.y;
    d_.flag_carrier[k][i] = kNoCarrier;
  }
  d_.bullet_count[i] = 0;
  pre_roll(i);
  std::memset(&d_.frames[static_cast<size_t>(i) * kStack * frame_], 0,
              sizeof(float) * kStack * frame_);
  d_.frame_head[i] = kStack - 1;
  push_frame(i);
  if (obs) observation(i, obs + static_cast<size_t>(i) * obs_dim_);
}

void TankDomain::observation(int i, float* out) const {
  stacked_frames(i, out);
  if (opt_.flag_goal) desired_goal(i, out + kStack * frame_);
}

void TankDomain::stacked_frames(int i, float* out) const {
  // Oldest first: the slot after the newest one is the oldest.
  const float* ring = &d_.frames[static_cast<size_t>(i) * kStack * frame_];
  const int head = d_.frame_head[i];
  const int first = (head + 1) % kStack;
  const int tail = kStack - first;  // frames from `first` to the ring's end
  std::memcpy(out, ring + first * frame_, sizeof(float) * tail * frame_);
  if (first) std::memcpy(out + tail * frame_, ring, sizeof(float) * first * frame_);
}

void TankDomain::demonstrate(int begin, int end, float* act) {
  for (int i = begin; i < end; ++i) demonstrator(i, act + 3 * static_cast<size_t>(i));
}

void TankDomain::episode_info(int i, double* out) const {
  const TankArrays& B = d_.tank[kBlue];
  const TankArrays& R = d_.tank[kRed];
  out[0] = B.captures[i];
  out[1] = R.captures[i];
  out[2] = B.deaths[i];
  out[3] = R.deaths[i];
  out[4] = B.captures[i] - R.captures[i];
  out[5] = B.pickups[i];
  out[6] = R.pickups[i];
  out[7] = B.shots[i];
  out[8] = R.shots[i];
  out[9] = d_.t[i];
}

std::vector<std::string> TankDomain::param_names() const {
  return kParams;
}

void TankDomain::set_param(int i, const std::string& key, double value) {
  if (i < 0 || i >= n_) {
    throw ConfigError("tank: instance " + std::to_string(i) + " out of range [0, " +
                      std::to_string(n_ - 1) + "]");
  }
  auto boolean = [&](const char* name) -> uint8_t {
    if (value != 0.0 && value != 1.0) {
      throw ConfigError(std::string("tank parameter '") + name + "' must be 0 or 1");
    }
    return value != 0.0;
  };
  if (key == "opponent_enabled") {
    d_.opponent_on[i] = boolean("opponent_enabled");
  } else if (key == "opponent_fire") {
    d_.opponent_fire[i] = boolean("opponent_fire");
  } else if (key == "episode_steps") {
    if (!(value >= 1 && value <= 1e7) || value != std::floor(value)) {
      throw ConfigError("tank parameter 'episode_steps' must be an integer in [1, 10000000]");
    }
    d_.episode_steps[i] = static_cast<int32_t>(value);
  } else {
    throw ConfigError("unknown tank parameter '" + key +
                      "'; known: opponent_enabled, opponent_fire, episode_steps");
  }
}

double TankDomain::get_param(int i, const std::string& key) const {
  if (i < 0 || i >= n_) {
    throw ConfigError("tank: instance " + std::to_string(i) + " out of range [0, " +
                      std::to_string(n_ - 1) + "]");
  }
  if (key == "opponent_enabled") return d_.opponent_on[i];
  if (key == "opponent_fire") return d_.opponent_fire[i];
  if (key == "episode_steps") return d_.episode_steps[i];
  throw ConfigError("unknown tank parameter '" + key +
                    "'; known: opponent_enabled, opponent_fire, episode_steps");
}

TankSnapshot TankDomain::snapshot(int i) const {
  TankSnapshot s;
  std::memset(static_cast<void*>(&s), 0,
              sizeof s);  // padding too, so equal states give equal bytes
#define TP_GET_TANK(type, name) s.tank[k].name = d_.tank[k].name[i];
  for (int k = 0; k < 2; ++k) {
    TP_TANK_FIELDS(TP_GET_TANK)
    s.flag[k].x = d_.flag_x[k][i];
    s.flag[k].y = d_.flag_y[k][i];
    s.flag[k].carrier = d_.flag_carrier[k][i];
  }
#undef TP_GET_TANK
#define TP_GET_BULLET(type, name) s.bullet[j].name = d_.bullet.name[i * kMaxBullets + j];
  for (int j = 0; j < kMaxBullets; ++j) {
    TP_BULLET_FIELDS(TP_GET_BULLET)
  }
#undef TP_GET_BULLET
#define TP_GET_INSTANCE(type, name) s.name = d_.name[i];
  TP_INSTANCE_FIELDS(TP_GET_INSTANCE)
#undef TP_GET_INSTANCE
  stacked_frames(i, s.frames);
  return s;
}

namespace {

// Refuses a snapshot whose values no game can reach before any of it is applied: carriers and
// bullet owners index the per-team arrays, and flags outside 0/1 break the rules' branches
// (found by tests/fuzz: a damaged state made a flag carrier of team 63).
void check_snapshot(const TankSnapshot& s) {
  auto bad = [](const std::string& what, long long v) {
    throw std::invalid_argument("tank snapshot: " + what + " out of range (" + std::to_string(v) +
                                "); the state is damaged or not from this build");
  };
  auto flag01 = [&](const char* what, uint8_t v) {
    if (v > 1) bad(what, v);
  };
  if (s.bullet_count < 0 || s.bullet_count > kMaxBullets) bad("bullet_count", s.bullet_count);
  if (s.t < 0 || s.t > s.episode_steps) bad("t", s.t);
  if (s.episode_steps < 1 || s.episode_steps > 10000000) bad("episode_steps", s.episode_steps);
  flag01("opponent_on", s.opponent_on);
  flag01("opponent_fire", s.opponent_fire);
  for (int k = 0; k < 2; ++k) {
    const TankSnapshot::Tank& T = s.tank[k];
    flag01("dead", T.dead);
    flag01("ghost", T.ghost);
    flag01("carrying", T.carrying);
    flag01("dest_blue", T.dest_blue);
    if (T.block > (kBlockUp | kBlockRight | kBlockDown | kBlockLeft)) bad("block", T.block);
    // Counters the rules only ever move within their cycles; outside them they overflow (found by
    // the fuzz campaign: reload = -2147483616 overflowed the observation's 100 - reload).
    if (T.reload < 0 || T.reload >= kReloadSteps) bad("reload", T.reload);
    if (T.ghost_counter < 0 || T.ghost_counter > kGhostCount + 1)
      bad("ghost_counter", T.ghost_counter);
    if (T.death_step < -10000000 || T.death_step > s.t) bad("death_step", T.death_step);
    if (s.flag[k].carrier != kNoCarrier && s.flag[k].carrier != kBlue &&
        s.flag[k].carrier != kRed) {
      bad("flag carrier", s.flag[k].carrier);
    }
  }
  for (int j = 0; j < s.bullet_count; ++j) {
    if (s.bullet[j].owner > 1) bad("bullet owner", s.bullet[j].owner);
    flag01("bullet term", s.bullet[j].term);
  }
}

}  // namespace

void TankDomain::restore(int i, const TankSnapshot& s) {
  check_snapshot(s);
#define TP_SET_TANK(type, name) d_.tank[k].name[i] = s.tank[k].name;
  for (int k = 0; k < 2; ++k) {
    TP_TANK_FIELDS(TP_SET_TANK)
    d_.flag_x[k][i] = s.flag[k].x;
    d_.flag_y[k][i] = s.flag[k].y;
    d_.flag_carrier[k][i] = s.flag[k].carrier;
  }
#undef TP_SET_TANK
#define TP_SET_BULLET(type, name) d_.bullet.name[i * kMaxBullets + j] = s.bullet[j].name;
  for (int j = 0; j < kMaxBullets; ++j) {
    TP_BULLET_FIELDS(TP_SET_BULLET)
  }
#undef TP_SET_BULLET
#define TP_SET_INSTANCE(type, name) d_.name[i] = s.name;
  TP_INSTANCE_FIELDS(TP_SET_INSTANCE)
#undef TP_SET_INSTANCE
  std::memcpy(&d_.frames[static_cast<size_t>(i) * kStack * frame_], s.frames,
              sizeof(float) * kStack * frame_);
  d_.frame_head[i] = kStack - 1;
}

std::vector<uint8_t> TankDomain::get_state(int i) const {
  const TankSnapshot s = snapshot(i);
  std::vector<uint8_t> out(12 + sizeof(TankSnapshot));
  const uint32_t header[3] = {kStateMagic, kStateVersion, static_cast<uint32_t>(frame_)};
  std::memcpy(out.data(), header, 12);
  std::memcpy(out.data() + 12, &s, sizeof s);
  return out;
}

void TankDomain::set_state(int i, const std::vector<uint8_t>& state) {
  uint32_t header[3] = {};
  if (state.size() != 12 + sizeof(TankSnapshot)) {
    throw std::invalid_argument("tank state: wrong size " + std::to_string(state.size()) +
                                " (expected " + std::to_string(12 + sizeof(TankSnapshot)) + ")");
  }
  std::memcpy(header, state.data(), 12);
  if (header[0] != kStateMagic || header[1] != kStateVersion) {
    throw std::invalid_argument("tank state: not a tank snapshot of this version");
  }
  if (header[2] != static_cast<uint32_t>(frame_)) {
    throw std::invalid_argument("tank state: frame size " + std::to_string(header[2]) +
                                " does not match this domain's " + std::to_string(frame_));
  }
  TankSnapshot s;
  std::memcpy(&s, state.data() + 12, sizeof s);
  restore(i, s);
}

void TankDomain::achieved_goal(int i, float* out) const {
  if (!opt_.flag_goal) return;
  // Normalised as the frame normalises positions: by the arena's width and height.
  out[0] = static_cast<float>(d_.tank[kBlue].x[i] / model_.arena_w);
  out[1] = static_cast<float>(d_.tank[kBlue].y[i] / model_.arena_h);
}

void TankDomain::desired_goal(int /*i*/, float* out) const {
  if (!opt_.flag_goal) return;
  // The flag's home, not where it lies: a dropped flag is the game's state, not the task's goal.
  out[0] = static_cast<float>(model_.flag_home[kRed].centre.x / model_.arena_w);
  out[1] = static_cast<float>(model_.flag_home[kRed].centre.y / model_.arena_h);
}

double TankDomain::flag_reach() const {
  // TankGeometry::circles for blue's square against the flag's: the pickup happens when the
  // centres are closer than this (in box2d_circles mode too, to within its float rounding).
  return kTankSize / 2 + model_.flag_home[kRed].size / 2 + kTouchMargin;
}

void TankDomain::goal_reward(int n, const float* achieved, const float* desired,
                             float* reward) const {
  if (!opt_.flag_goal) return;
  // The paper's {0, 1}: 1 where blue stands close enough to pick the flag up. The touch test of
  // step t + 1 uses blue's position after step t, so the reward of step t's achieved goal is 1
  // exactly when the next step finds blue touching a flag at its home.
  const double reach = flag_reach();
  for (int j = 0; j < n; ++j) {
    const double dx = (double(achieved[2 * j]) - desired[2 * j]) * model_.arena_w;
    const double dy = (double(achieved[2 * j + 1]) - desired[2 * j + 1]) * model_.arena_h;
    reward[j] = dx * dx + dy * dy < reach * reach ? 1.0f : 0.0f;
  }
}

std::unique_ptr<Domain> make_tank_domain(int n, const Config& config) {
  return std::make_unique<TankDomain>(n, read_tank_options(config));
}

}  // namespace tp::tank
