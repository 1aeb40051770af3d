// `taskphase render DOMAIN`: plays one episode of a domain with a built-in policy or a trained
// agent and draws it to PNG files.
#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include <cairo.h>
#include <fontconfig/fontconfig.h>

#include "batch/builtin_policies.h"
#include "batch/evaluate.h"
#include "core/config.h"
#include "core/domain.h"
#include "core/rng.h"
#include "engine/arm/arm_domain.h"
#include "engine/arm/arm_render.h"
#include "engine/registry.h"
#include "engine/tank/tank_domain.h"
#include "engine/tank/tank_render.h"
#include "learners/agent.h"
#include "shell/commands.h"
#include "shell/trained_policy.h"

namespace tp::shell {
namespace {

struct RenderArgs {
  std::string domain;
  std::string policy = "demonstrator";
  uint64_t seed = 1;
  int steps = 600;
  std::string out;                                           // final picture
  std::string frames_dir;                                    // numbered pictures
  int every = 1;                                             // frame interval for --frames
  std::vector<std::pair<std::string, std::string>> options;  // domain config key=value
};

// "true"/"false" become flags, numbers become numbers, anything else stays text.
Config domain_config(const RenderArgs& a) {
  Config c;
  for (const auto& [k, v] : a.options) c.set_parsed(k, v);
  return c;
}

bool parse(int argc, char** argv, RenderArgs& a) {
  for (int i = 1; i < argc; ++i) {
    const std::string k = argv[i];
    auto value = [&]() -> const char* {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "taskphase render: %s needs a value\n", k.c_str());
        return nullptr;
      }
      return argv[++i];
    };
    const char* v = nullptr;
    if (k == "--policy") {
      if (!(v = value())) return false;
      a.policy = v;
    } else if (k == "--seed") {
      if (!(v = value())) return false;
      a.seed = std::strtoull(v, nullptr, 10);
    } else if (k == "--steps") {
      if (!(v = value())) return false;
      a.steps = std::atoi(v);
      if (a.steps < 0 || a.steps > 10000000) {
        std::fprintf(stderr,
                     "taskphase render: --steps %s is out of range; allowed [0, 10000000]\n", v);
        return false;
      }
    } else if (k == "-o" || k == "--output") {
      if (!(v = value())) return false;
      a.out = v;
    } else if (k == "--frames") {
      if (!(v = value())) return false;
      a.frames_dir = v;
    } else if (k == "--every") {
      if (!(v = value())) return false;
      a.every = std::atoi(v);
      if (a.every < 1) {
        std::fprintf(stderr, "taskphase render: --every must be >= 1\n");
        return false;
      }
    } else if (k.find('=') != std::string::npos && k[0] != '-') {
      const auto eq = k.find('=');
      a.options.emplace_back(k.substr(0, eq), k.substr(eq + 1));
    } else if (a.domain.empty() && k[0] != '-') {
      a.domain = k;
    } else {
      std::fprintf(stderr, "taskphase render: unknown argument '%s' (see --help)\n", k.c_str());
      return false;
    }
  }
  if (a.domain.empty()) {
    std::fprintf(stderr, "taskphase render: name a domain, e.g. `taskphase render tank`\n");
    return false;
  }
  if (a.out.empty() && a.frames_dir.empty()) a.out = "game.png";
  return true;
}

std::string frame_path(const std::string& dir, int index) {
  char name[32];
  std::snprintf(name, sizeof name, "frame_%06d.png", index);
  return (std::filesystem::path(dir) / name).string();
}

// The policy --policy names for a one-instance `domain`: a built-in one, or a trained agent's
// (a checkpoint file or DB:RUN) acting with its mean action.
std::shared_ptr<BatchPolicy> make_policy(const RenderArgs& a, Domain& domain) {
  if (is_builtin_policy_name(a.policy))
    return make_builtin_policy(builtin_policy_from_name(a.policy), domain, 1, a.seed);
  const auto bytes = trained_checkpoint(a.policy);
  if (!bytes)
    throw ConfigError("--policy '" + a.policy + "' is not " + builtin_policy_names() +
                      ", a checkpoint file or DB:RUN");
  const DomainSpec& spec = domain.spec();
  return policy_from_checkpoint(*bytes, spec.observation.dim(), spec.action.dim(), nullptr);
}

// Instance 0's next action from `policy` (mean action, clamped into the box like evaluation's).
void next_action(BatchPolicy& policy, const DomainSpec& spec, const float* obs, float* act) {
  std::vector<float> noise(spec.action.dim(), 0.0f);
  float logp = 0, value = 0;
  policy.act(obs, 1, noise.data(), true, act, &logp, &value);
  clamp_actions(spec.action, 1, act);
}

// A short name of the policy for captions (a file's name without its folders).
std::string policy_label(const std::string& policy) {
  return std::filesystem::path(policy).filename().string();
}

int render_tank(const RenderArgs& a) {
  auto domain = make_domain("tank", 1, domain_config(a));
  auto& game = dynamic_cast<tank::TankDomain&>(*domain);
  auto policy = make_policy(a, game);
  std::vector<float> obs(game.spec().observation.dim());
  float act[3], reward;
  uint8_t terminated, truncated;
  // Instance 0, episode 0 of the batch's seeding scheme, so pictures match evaluations.
  game.reset(0, derive_seed(a.seed, 0, 0), obs.data());
  tank::TankPainter painter(game.model());
  const std::string label = policy_label(a.policy);
  auto caption = [&](const tank::TankSnapshot& s) {
    char text[160];
    std::snprintf(text, sizeof text, "tank   step %d   policy %s   seed %llu", s.t, label.c_str(),
                  static_cast<unsigned long long>(a.seed));
    return std::string(text);
  };
  if (!a.frames_dir.empty()) std::filesystem::create_directories(a.frames_dir);
  tank::TankSnapshot s = game.snapshot(0);
  painter.record(s);
  int frames = 0;
  if (!a.frames_dir.empty()) painter.write_png(s, caption(s), frame_path(a.frames_dir, frames++));
  for (int t = 1; t <= a.steps; ++t) {
    next_action(*policy, game.spec(), obs.data(), act);
    game.step(0, 1, act, obs.data(), &reward, &terminated, &truncated);
    s = game.snapshot(0);
    painter.record(s);
    if (!a.frames_dir.empty() && t % a.every == 0) {
      painter.write_png(s, caption(s), frame_path(a.frames_dir, frames++));
    }
    if (truncated && t < a.steps) {
      std::printf("episode ended at step %d (time limit); stopping there\n", t);
      break;
    }
  }
  if (!a.out.empty()) painter.write_png(s, caption(s), a.out);
  std::printf("%s: blue %d captures %d deaths, red %d captures %d deaths\n", caption(s).c_str(),
              s.tank[tank::kBlue].captures, s.tank[tank::kBlue].deaths, s.tank[tank::kRed].captures,
              s.tank[tank::kRed].deaths);
  if (!a.out.empty()) std::printf("wrote %s\n", a.out.c_str());
  if (frames) std::printf("wrote %d frames to %s\n", frames, a.frames_dir.c_str());
  return 0;
}

// pickplace / slide / reach: one 50-step episode, top view and side view with the trails.
int render_arm(const RenderArgs& a) {
  auto domain = make_domain(a.domain, 1, domain_config(a));
  auto& d = dynamic_cast<arm::ArmDomain&>(*domain);
  auto policy = make_policy(a, d);
  std::vector<float> act(d.spec().action.dim(), 0.0f), obs(d.spec().observation.dim()), rew(1);
  std::vector<uint8_t> term(1), trunc(1);
  d.reset(0, derive_seed(a.seed, 0, 0), obs.data());
  std::vector<arm::ArmFrame> frames{arm::capture_frame(d, 0, 0.0)};
  const int steps = std::min(d.spec().max_episode_steps, a.steps);
  for (int s = 0; s < steps; ++s) {
    next_action(*policy, d.spec(), obs.data(), act.data());
    d.step(0, 1, act.data(), obs.data(), rew.data(), term.data(), trunc.data());
    frames.push_back(arm::capture_frame(d, 0, rew[0]));
    if (term[0] || trunc[0]) break;
  }
  const std::string label = policy_label(a.policy);
  const std::string title = a.domain + "  policy " + label + "  seed " + std::to_string(a.seed);
  const double thr = d.options().distance_threshold;
  if (!a.frames_dir.empty()) {
    std::filesystem::create_directories(a.frames_dir);
    int index = 0;
    for (size_t k = 0; k < frames.size(); k += std::max(1, a.every))
      arm::draw_arm_png(d.model(), thr, frames, static_cast<int>(k), title,
                        frame_path(a.frames_dir, index++));
  }
  if (!a.out.empty())
    arm::draw_arm_png(d.model(), thr, frames, static_cast<int>(frames.size()) - 1, title, a.out);
  std::vector<double> info(d.spec().episode_keys.size());
  d.episode_info(0, info.data());
  std::printf("%s  %s  seed %llu: success %g  success_any %g  final_distance %.4f\n",
              a.domain.c_str(), label.c_str(), static_cast<unsigned long long>(a.seed), info[0],
              info[1], info[2]);
  if (!a.out.empty()) std::printf("wrote %s\n", a.out.c_str());
  if (!a.frames_dir.empty()) std::printf("wrote frames to %s\n", a.frames_dir.c_str());
  return 0;
}

// One renderer per domain family; other domains add their line here.
using Renderer = int (*)(const RenderArgs&);
const std::map<std::string, Renderer>& renderers() {
  static const std::map<std::string, Renderer> table = {
      {"tank", render_tank},
      {"pickplace", render_arm},
      {"slide", render_arm},
      {"reach", render_arm},
  };
  return table;
}

int render_main(int argc, char** argv) {
  RenderArgs a;
  if (!parse(argc, argv, a)) return 2;
  const auto it = renderers().find(a.domain);
  if (it == renderers().end()) {
    std::string known;
    for (const auto& [name, fn] : renderers()) known += (known.empty() ? "" : ", ") + name;
    std::fprintf(stderr, "taskphase render: no renderer for domain '%s'; known: %s\n",
                 a.domain.c_str(), known.c_str());
    return 2;
  }
  int status = 1;
  try {
    status = it->second(a);
  } catch (const std::exception& e) {
    std::fprintf(stderr, "taskphase render: %s\n", e.what());
  }
  // Release Cairo's and fontconfig's process-wide font caches: nothing draws after this, and a
  // leak checker on the executable then sees only what the program itself left behind.
  cairo_debug_reset_static_data();
  FcFini();
  return status;
}

}  // namespace

extern const Command command_render{
    "render",
    "DOMAIN [--policy P] [--seed S] [--steps T] [-o FILE.png] [--frames DIR] [--every K] "
    "[key=value ...]",
    "play one episode with a built-in policy or a trained agent and draw it to PNG",
    "Plays instance 0 of DOMAIN from episode seed derive_seed(S, 0, 0) (the same game as\n"
    "instance 0 of a batch seeded with S) and draws it with Cairo.\n\n"
    "  --policy P     demonstrator (default) | stochastic_demonstrator | random (uniform over\n"
    "                 the action box) | idle, or a trained agent: a checkpoint file\n"
    "                 (agent:save) or DB:RUN, the latest checkpoint of run RUN in results\n"
    "                 database DB (its mean action, as evaluation plays it)\n"
    "  --seed S       base seed (default 1)\n"
    "  --steps T      steps to play (default 600); stops early at the episode's time limit\n"
    "  -o FILE.png    the picture after the last step (default game.png unless --frames)\n"
    "  --frames DIR   also write DIR/frame_000000.png, ... (one per --every steps; the\n"
    "                 sequence becomes a video with: ffmpeg -framerate 30 -i\n"
    "                 DIR/frame_%06d.png game.mp4)\n"
    "  --every K      frame interval for --frames (default 1)\n"
    "  key=value      domain configuration, e.g. collision_mode=box2d_true_shapes,\n"
    "                 opponent=false (validated by the domain: unknown keys are errors)\n\n"
    "tank: arena, obstacles, bases with their 85 px capture reach (dashed), flags, tanks (body\n"
    "rotated by the heading, barrel along the motion direction, dashed while a ghost), bullets\n"
    "with a streak, and each tank's trail over the last 150 steps.\n"
    "pickplace, slide: top view and side view of the table, object, goal (success ball),\n"
    "gripper with its fingers, the reach limit, and the gripper's and object's trails over the\n"
    "50-step episode.\n"
    "reach: the same without the object (the gripper itself must reach the goal).\n",
    render_main};

}  // namespace tp::shell
