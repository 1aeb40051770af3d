// Parsing of arm task model files and access to the built-in models.
#include "engine/arm/arm_model.h"

#include <cmath>
#include <fstream>
#include <functional>
#include <map>
#include <set>
#include <sstream>
#include <vector>

#include "core/config.h"

namespace tp::arm {

// Defined in the generated arm_model_data.cpp (the contents of data/arm/*.model).
extern const char* const kPickPlaceModelText;
extern const char* const kSlideModelText;
extern const char* const kReachModelText;

namespace {

struct Entry {
  int line = 0;
  std::vector<std::string> words;
};

[[noreturn]] void fail(const std::string& origin, int line, const std::string& what) {
  throw ConfigError("arm model " + origin + (line > 0 ? ":" + std::to_string(line) : "") + ": " +
                    what);
}

class Reader {
 public:
  Reader(const std::string& text, std::string origin) : origin_(std::move(origin)) {
    std::istringstream in(text);
    std::string raw;
    int line = 0;
    while (std::getline(in, raw)) {
      ++line;
      if (auto hash = raw.find('#'); hash != std::string::npos) raw.resize(hash);
      std::istringstream words(raw);
      Entry e;
      e.line = line;
      for (std::string w; words >> w;) e.words.push_back(w);
      if (e.words.empty()) continue;
      const std::string key = e.words.front();
      e.words.erase(e.words.begin());
      if (entries_.count(key)) fail(origin_, line, "key '" + key + "' is repeated");
      entries_[key] = std::move(e);
    }
  }

  const Entry& get(const std::string& key) {
    used_.insert(key);
    auto it = entries_.find(key);
    if (it == entries_.end()) fail(origin_, 0, "missing key '" + key + "'");
    return it->second;
  }

  std::vector<double> numbers(const std::string& key, size_t count, double lo, double hi) {
    const Entry& e = get(key);
    if (e.words.size() != count) {
      fail(origin_, e.line,
           "key '" + key + "' needs " + std::to_string(count) + " number(s), got " +
               std::to_string(e.words.size()));
    }
    std::vector<double> out;
    for (const std::string& w : e.words) {
      size_t used = 0;
      double v = 0.0;
      try {
        v = std::stod(w, &used);
      } catch (const std::exception&) {
        used = 0;
      }
      if (used != w.size() || !std::isfinite(v)) {
        fail(origin_, e.line, "key '" + key + "': '" + w + "' is not a finite number");
      }
      if (v < lo || v > hi) {
        std::ostringstream os;
        os << "key '" << key << "' = " << v << " is out of range [" << lo << ", " << hi << "]";
        fail(origin_, e.line, os.str());
      }
      out.push_back(v);
    }
    return out;
  }
  double number(const std::string& key, double lo, double hi) { return numbers(key, 1, lo, hi)[0]; }
  Vec3 vec3(const std::string& key, double lo, double hi) {
    auto v = numbers(key, 3, lo, hi);
    return {v[0], v[1], v[2]};
  }
  std::string word(const std::string& key, const std::vector<std::string>& allowed) {
    const Entry& e = get(key);
    std::string all;
    for (const auto& a : allowed) all += (all.empty() ? "" : " | ") + a;
    if (e.words.size() != 1) fail(origin_, e.line, "key '" + key + "' needs one of " + all);
    for (const auto& a : allowed) {
      if (e.words[0] == a) return a;
    }
    fail(origin_, e.line, "key '" + key + "' = '" + e.words[0] + "'; allowed: " + all);
  }

  void reject_unknown() const {
    for (const auto& [key, e] : entries_) {
      if (!used_.count(key)) fail(origin_, e.line, "unknown key '" + key + "'");
    }
  }

 private:
  std::string origin_;
  std::map<std::string, Entry> entries_;
  std::set<std::string> used_;
};

}  // namespace

ArmModel parse_arm_model(const std::string& text, const std::string& origin) {
  Reader r(text, origin);
  ArmModel m;
  const std::string task = r.word("task", {"pick_and_place", "slide", "reach"});
  m.task = task == "slide" ? Task::kSlide : task == "reach" ? Task::kReach : Task::kPickAndPlace;
  m.physics_dt = r.number("physics_dt", 1e-4, 0.05);
  m.substeps = static_cast<int>(r.number("substeps", 1, 1000));
  m.max_steps = static_cast<int>(r.number("max_steps", 1, 100000));
  m.solver_iterations = static_cast<int>(r.number("solver_iterations", 1, 1000));
  m.table_center = r.vec3("table_center", -100, 100);
  m.table_half = r.vec3("table_half", 1e-3, 100);
  m.table_friction = r.vec3("table_friction", 0, 10);
  m.floor_z = r.number("floor_z", -100, 100);
  m.object_shape = r.word("object_shape", {"box", "cylinder"}) == "box" ? ObjectShape::kBox
                                                                        : ObjectShape::kCylinder;
  m.object_half = r.vec3("object_half", 1e-3, 1);
  m.object_mass = r.number("object_mass", 1e-3, 1e3);
  m.object_friction = r.vec3("object_friction", 0, 10);
  auto damping = r.numbers("object_damping", 2, 0, 1);
  m.object_damping = {damping[0], damping[1]};
  auto settle = r.numbers("object_settle_xy", 2, -100, 100);
  m.object_settle_xy = {settle[0], settle[1]};
  m.object_upright = r.number("object_upright", 0, 1) != 0.0;
  m.gripper_start = r.vec3("gripper_start", -100, 100);
  m.fingers_actuated = r.number("fingers_actuated", 0, 1) != 0.0;
  m.palm_offset_z = r.number("palm_offset_z", 0, 1);
  m.palm_half = r.vec3("palm_half", 1e-3, 1);
  m.palm_mass = r.number("palm_mass", 1e-3, 1e4);
  m.finger_offset_z = r.number("finger_offset_z", -1, 1);
  m.finger_half = r.vec3("finger_half", 1e-3, 1);
  m.finger_base_y = r.number("finger_base_y", 0, 1);
  m.finger_mass = r.number("finger_mass", 1e-3, 1e4);
  m.finger_q_max = r.number("finger_q_max", 0, 1);
  m.finger_ctrl_max = r.number("finger_ctrl_max", 0, 10);
  m.finger_kp = r.number("finger_kp", 0, 1e8);
  m.finger_kd = r.number("finger_kd", 0, 1e8);
  m.finger_friction = r.vec3("finger_friction", 0, 10);
  m.gripper_object_restitution = r.number("gripper_object_restitution", 0, 1);
  m.drive_kp = r.number("drive_kp", 0, 1e6);
  m.drive_kd = r.number("drive_kd", 0, 1e5);
  m.action_scale = r.number("action_scale", 0, 1);
  m.gripper_sag_accel = r.number("gripper_sag_accel", 0, 10);
  m.workspace_min = r.vec3("workspace_min", -100, 100);
  m.workspace_max = r.vec3("workspace_max", -100, 100);
  m.collision_margin = r.number("collision_margin", 1e-5, 0.04);
  m.object_range = r.number("object_range", 0, 10);
  m.target_range = r.number("target_range", 0, 10);
  m.target_offset = r.vec3("target_offset", -10, 10);
  m.min_object_distance = r.number("min_object_distance", 0, 10);
  m.goal_air_prob = r.number("goal_air_prob", 0, 1);
  m.goal_air_max = r.number("goal_air_max", 0, 10);
  m.max_object_speed = r.number("max_object_speed", 0.1, 1000);
  m.fall_margin = r.number("fall_margin", 0, 10);
  r.reject_unknown();
  for (int k = 0; k < 3; ++k) {
    if (m.workspace_min[k] > m.workspace_max[k]) fail(origin, 0, "workspace_min > workspace_max");
  }
  // The rejection sampler would never end if the exclusion disc covered the whole square.
  if (m.min_object_distance >= m.object_range * std::sqrt(2.0) * 0.999) {
    fail(origin, 0, "min_object_distance must be smaller than the corner of object_range");
  }
  return m;
}

ArmModel load_arm_model(const std::string& path) {
  std::ifstream in(path);
  if (!in) throw ConfigError("config key 'model_file': cannot read '" + path + "'");
  std::ostringstream text;
  text << in.rdbuf();
  return parse_arm_model(text.str(), path);
}

ArmModel default_arm_model(Task task) {
  switch (task) {
    case Task::kSlide:
      return parse_arm_model(kSlideModelText, "data/arm/slide.model");
    case Task::kReach:
      return parse_arm_model(kReachModelText, "data/arm/reach.model");
    case Task::kPickAndPlace:
      break;
  }
  return parse_arm_model(kPickPlaceModelText, "data/arm/pickplace.model");
}

}  // namespace tp::arm
