// Measures the arm tasks against the original's calibration numbers and policy success rates.
//
//   arm_fidelity calibrate [pickplace_model=FILE] [slide_model=FILE]
//   arm_fidelity eval <pickplace|slide> <demonstrator|random|idle> [episodes=1000] [seed=1]
//                [threads=2] [key=value ...domain options]
//   arm_fidelity speed <pickplace|slide> <demonstrator|random|idle> [n=1024] [threads=2]
//                [steps=100] [key=value ...domain options, e.g. instances_per_world=8]
//   arm_fidelity slide_failures [episodes=1000] [seed=1] [key=value ...domain options]
#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <map>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "batch/builtin_policies.h"
#include "core/rng.h"
#include "engine/arm/arm_domain.h"

using namespace tp;
using namespace tp::arm;

namespace {

std::unique_ptr<ArmDomain> make(const std::string& name, int n, const Config& cfg) {
  auto d = name == "slide" ? make_slide_domain(n, cfg) : make_pickplace_domain(n, cfg);
  cfg.reject_unknown(name);
  return std::unique_ptr<ArmDomain>(static_cast<ArmDomain*>(d.release()));
}

// The key=value arguments of a command: each command takes its own keys, the rest are domain
// options.
class Options {
 public:
  Options(int argc, char** argv, int from) {
    for (int k = from; k < argc; ++k) {
      const std::string a = argv[k];
      const auto eq = a.find('=');
      if (eq == std::string::npos) throw ConfigError("expected key=value, got " + a);
      values_[a.substr(0, eq)] = a.substr(eq + 1);
    }
  }
  int integer(const std::string& key, int def) {
    const auto v = take(key);
    return v ? std::stoi(*v) : def;
  }
  uint64_t seed(uint64_t def) {
    const auto v = take("seed");
    return v ? std::stoull(*v) : def;
  }
  // What no command key took.
  Config domain() const {
    Config cfg;
    for (const auto& [k, v] : values_) cfg.set_parsed(k, v);
    return cfg;
  }

 private:
  std::optional<std::string> take(const std::string& key) {
    auto it = values_.find(key);
    if (it == values_.end()) return std::nullopt;
    std::string v = it->second;
    values_.erase(it);
    return v;
  }
  std::map<std::string, std::string> values_;
};

struct StepBufs {
  std::vector<float> act, obs, rew;
  std::vector<uint8_t> term, trunc;
  explicit StepBufs(int n) : act(n * 4), obs(n * 28), rew(n), term(n), trunc(n) {}
};

void one_step(ArmDomain& d, StepBufs& b, const std::array<float, 4>& a) {
  for (int k = 0; k < 4; ++k) b.act[k] = a[k];
  d.step(0, 1, b.act.data(), b.obs.data(), b.rew.data(), b.term.data(), b.trunc.data());
}

void calibrate(const std::string& pp_model, const std::string& slide_model) {
  Config cfg;
  if (!pp_model.empty()) cfg.set("model_file", pp_model);
  {
    auto d = make("pickplace", 1, cfg);
    StepBufs b(1);
    std::printf("pickplace: initial grip (%.6f, %.6f, %.6f), height_offset %.6f\n",
                d->initial_grip()[0], d->initial_grip()[1], d->initial_grip()[2],
                d->height_offset());
    d->reset(0, 7, b.obs.data());
    d->set_object_pose(0, {1.1, 0.45, d->height_offset()}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0});
    std::printf("a=(1,0,0,0) per-step dx:");
    for (int s = 0; s < 10; ++s) {
      const float x0 = d->instances().grip[0];
      one_step(*d, b, {1, 0, 0, 0});
      std::printf(" %.4f", d->instances().grip[0] - x0);
    }
    std::printf("  (x now %.4f)\n", d->instances().grip[0]);
    d->reset(0, 7, b.obs.data());
    d->set_object_pose(0, {1.1, 0.45, d->height_offset()}, {1, 0, 0, 0}, {0, 0, 0}, {0, 0, 0});
    std::printf("a=(0,0,-1,0) per-step dz:");
    for (int s = 0; s < 8; ++s) {
      const float z0 = d->instances().grip[2];
      one_step(*d, b, {0, 0, -1, 0});
      std::printf(" %.4f", d->instances().grip[2] - z0);
    }
    std::printf("  (grip z now %.4f)\n", d->instances().grip[2]);
    d->reset(0, 7, b.obs.data());
    std::printf("a=0 drift dz over 10 steps: %.6f\n", [&] {
      const float z0 = d->instances().grip[2];
      for (int s = 0; s < 10; ++s) one_step(*d, b, {0, 0, 0, 0});
      return d->instances().grip[2] - z0;
    }());
    d->reset(0, 7, b.obs.data());
    std::printf("a3=+1 from closed, qR per step:");
    for (int s = 0; s < 4; ++s) {
      one_step(*d, b, {0, 0, 0, 1});
      std::printf(" %.4f", d->instances().finger_q[0]);
    }
    std::printf("\na3=-1 from open, qR per step:");
    for (int s = 0; s < 4; ++s) {
      one_step(*d, b, {0, 0, 0, -1});
      std::printf(" %.4f", d->instances().finger_q[0]);
    }
    std::printf("\n");
    // Grasp, lift and carry at full speed with the 3-branch controller; track the cube's slip
    // relative to the grip point once it is held above the table.
    Config c3;
    if (!pp_model.empty()) c3.set("model_file", pp_model);
    c3.set("demonstrator", std::string("three_branch"));
    auto g = make("pickplace", 1, c3);
    g->reset(0, 3, b.obs.data());
    g->set_goal(0, {g->initial_grip()[0], g->initial_grip()[1], 0.85});
    double rel0 = 0, worst = 0;
    bool held = false;
    for (int s = 0; s < 50; ++s) {
      g->demonstrate(0, 1, b.act.data());
      g->step(0, 1, b.act.data(), b.obs.data(), b.rew.data(), b.term.data(), b.trunc.data());
      const auto& in = g->instances();
      const double rel = in.obj[2] - in.grip[2];
      if (!held && in.obj[2] > g->height_offset() + 0.02) {
        held = true;
        rel0 = rel;
      }
      if (held) worst = std::max(worst, std::fabs(rel - rel0));
      if (std::getenv("ARM_TRACE")) {
        std::printf(
            "  s=%2d act=(%.2f %.2f %.2f %.2f) grip=(%.3f %.3f %.3f) obj=(%.3f %.3f %.3f) q=%.4f "
            "%.4f\n",
            s, b.act[0], b.act[1], b.act[2], b.act[3], in.grip[0], in.grip[1], in.grip[2],
            in.obj[0], in.obj[1], in.obj[2], in.finger_q[0], in.finger_q[1]);
      }
    }
    std::printf("3-branch lift to z=0.85: cube z %.4f, q %.4f, worst slip %.5f m, held=%d\n",
                g->instances().obj[2], g->instances().finger_q[0], worst, held ? 1 : 0);
  }
  {
    Config sc;
    if (!slide_model.empty()) sc.set("model_file", slide_model);
    auto d = make("slide", 1, sc);
    StepBufs b(1);
    std::printf("slide: initial grip (%.6f, %.6f, %.6f), height_offset %.6f\n",
                d->initial_grip()[0], d->initial_grip()[1], d->initial_grip()[2],
                d->height_offset());
    d->reset(0, 7, b.obs.data());
    d->set_object_pose(0, {1.3, 0.75, d->height_offset()}, {1, 0, 0, 0}, {1, 0, 0}, {0, 0, 0});
    std::printf("puck kicked at 1 m/s, speed per step:");
    float prev = 1.0f;
    double decel_sum = 0;
    int decel_n = 0;
    for (int s = 0; s < 30; ++s) {
      one_step(*d, b, {0, 0, 0, 0});
      const float v = d->instances().obj_vel[0];
      if (s < 8) std::printf(" %.3f", v);
      if (v > 0.25f) {
        decel_sum += (prev - v) / 0.04;
        ++decel_n;
      }
      prev = v;
    }
    std::printf("\n  mean deceleration above 0.25 m/s: %.3f m/s^2; slid to x=%.3f\n",
                decel_n ? decel_sum / decel_n : 0.0, d->instances().obj[0]);
    d->reset(0, 7, b.obs.data());
    std::printf("slide a=(1,0,0,0) per-step dx:");
    for (int s = 0; s < 10; ++s) {
      const float x0 = d->instances().grip[0];
      one_step(*d, b, {1, 0, 0, 0});
      std::printf(" %.4f", d->instances().grip[0] - x0);
    }
    std::printf("  (x now %.4f)\n", d->instances().grip[0]);
  }
}

struct Totals {
  int episodes = 0, success = 0, success_any = 0, terminated = 0;
  double final_distance = 0, mean_reward = 0;
};

void eval(const std::string& task, const std::string& policy, int episodes, uint64_t seed,
          int threads, const Config& cfg) {
  const int n = std::min(episodes, 256);
  auto d = make(task, n, cfg);
  const int steps = d->spec().max_episode_steps;
  std::vector<Totals> per_thread(threads);
  const auto t0 = std::chrono::steady_clock::now();
  int64_t env_steps = 0;
  for (int base = 0; base < episodes; base += n) {
    const int m = std::min(n, episodes - base);
    // Thread ranges hold whole Bullet worlds (chunk() instances each).
    auto split = [&](int t) {
      const int c = d->chunk();
      return std::min(m, (m * t / threads + c - 1) / c * c);
    };
    auto work = [&](int tid) {
      const int b0 = split(tid), b1 = split(tid + 1);
      if (b0 == b1) return;
      StepBufs buf(n);
      std::vector<Rng> rngs;
      for (int i = b0; i < b1; ++i) {
        d->reset(i, derive_seed(seed, base + i), buf.obs.data());
        rngs.push_back(Rng::stream(seed, base + i, 99));
      }
      std::vector<uint8_t> done(n, 0);
      for (int s = 0; s < steps; ++s) {
        if (policy == "demonstrator") {
          d->demonstrate(b0, b1, buf.act.data());
        } else {
          for (int i = b0; i < b1; ++i) {
            float* a = &buf.act[4 * size_t(i)];
            policy == "random" ? random_action(d->spec(), rngs[i - b0], a)
                               : idle_action(d->spec(), a);
          }
        }
        // The whole range steps (a world steps as a whole anyway); an instance whose episode
        // ended early is recorded once and its later steps are ignored. Instances never
        // influence each other, so this counts exactly what stepping each alone would.
        d->step(b0, b1, buf.act.data(), buf.obs.data(), buf.rew.data(), buf.term.data(),
                buf.trunc.data());
        for (int i = b0; i < b1; ++i) {
          if (!done[i]) {
            if (buf.term[i] || buf.trunc[i]) {
              done[i] = 1;
              double info[4];
              d->episode_info(i, info);
              Totals& t = per_thread[tid];
              t.episodes += 1;
              t.success += info[0] > 0.5;
              t.success_any += info[1] > 0.5;
              t.final_distance += info[2];
              t.mean_reward += info[3];
              t.terminated += buf.term[i];
            }
          }
        }
      }
    };
    std::vector<std::thread> pool;
    for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
    work(0);
    for (auto& th : pool) th.join();
    env_steps += static_cast<int64_t>(m) * steps;
  }
  const double secs = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  Totals t;
  for (const Totals& p : per_thread) {
    t.episodes += p.episodes;
    t.success += p.success;
    t.success_any += p.success_any;
    t.terminated += p.terminated;
    t.final_distance += p.final_distance;
    t.mean_reward += p.mean_reward;
  }
  std::printf(
      "%s %s: episodes=%d success=%.3f success_any=%.3f mean_reward=%.3f final_distance=%.4f "
      "terminated=%d (%.1f s, %.0f env-steps/s)\n",
      task.c_str(), policy.c_str(), t.episodes, double(t.success) / t.episodes,
      double(t.success_any) / t.episodes, t.mean_reward / t.episodes, t.final_distance / t.episodes,
      t.terminated, secs, env_steps / secs);
}

double thread_cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &ts);
  return ts.tv_sec + 1e-9 * ts.tv_nsec;
}

// Env-step throughput of the domain alone (no VecEnv): each thread drives its contiguous range.
// Also reports steps per CPU-second of the stepping threads, which a loaded machine distorts less
// than wall time.
void speed(const std::string& task, const std::string& policy, int n, int threads, int steps,
           const Config& cfg) {
  const auto c0 = std::chrono::steady_clock::now();
  auto d = make(task, n, cfg);
  const double build_s =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - c0).count();
  std::vector<double> cpu(threads, 0.0);
  StepBufs buf(n);
  for (int i = 0; i < n; ++i) d->reset(i, derive_seed(1, i), buf.obs.data());
  const auto t0 = std::chrono::steady_clock::now();
  // Thread ranges hold whole Bullet worlds (chunk() instances each).
  auto split = [&](int t) {
    const int c = d->chunk();
    return std::min(n, (n * t / threads + c - 1) / c * c);
  };
  auto work = [&](int tid) {
    const int b0 = split(tid), b1 = split(tid + 1);
    const double start = thread_cpu_seconds();
    Rng rng = Rng::stream(7, tid);
    for (int s = 0; s < steps; ++s) {
      if (policy == "demonstrator") {
        d->demonstrate(b0, b1, buf.act.data());
      } else {
        for (int i = b0; i < b1; ++i) {
          float* a = &buf.act[4 * size_t(i)];
          policy == "random" ? random_action(d->spec(), rng, a) : idle_action(d->spec(), a);
        }
      }
      d->step(b0, b1, buf.act.data(), buf.obs.data(), buf.rew.data(), buf.term.data(),
              buf.trunc.data());
      for (int i = b0; i < b1; ++i) {
        if (buf.term[i] || buf.trunc[i]) d->reset(i, derive_seed(2, i, s), buf.obs.data());
      }
    }
    cpu[tid] = thread_cpu_seconds() - start;
  };
  std::vector<std::thread> pool;
  for (int t = 1; t < threads; ++t) pool.emplace_back(work, t);
  work(0);
  for (auto& th : pool) th.join();
  const double wall = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  double cpu_sum = 0;
  for (double c : cpu) cpu_sum += c;
  const double total = static_cast<double>(n) * steps;
  std::printf(
      "%s %s n=%d threads=%d steps=%d: build %.2f s, wall %.2f s, env_steps_per_s=%.0f, "
      "per CPU-second %.0f (x%d threads = %.0f if each thread had a core)\n",
      task.c_str(), policy.c_str(), n, threads, steps, build_s, wall, total / wall, total / cpu_sum,
      threads, threads * total / cpu_sum);
}

// Where the slide script's pucks end relative to their goal: success, short of the goal, beyond it
// or beside it (along the puck's start-to-goal line), and how fast the puck leaves the gripper.
void slide_failures(int episodes, uint64_t seed, const Config& cfg) {
  const int n = std::min(episodes, 250);
  auto d = make("slide", n, cfg);
  const ArmInstances& in = d->instances();
  StepBufs buf(n);
  int total = 0, success = 0, short_of = 0, beyond = 0, beside = 0, fell = 0, released = 0;
  double release_speed = 0;
  for (int base = 0; base < episodes; base += n) {
    const int m = std::min(n, episodes - base);
    std::vector<std::array<double, 4>> line(m);  // puck start xy, goal xy
    std::vector<std::array<double, 2>> end(m);   // puck xy when the episode ended
    std::vector<double> release(m, -1.0);
    std::vector<uint8_t> done(m, 0), succeeded(m, 0);
    for (int i = 0; i < m; ++i) {
      d->reset(i, derive_seed(seed, base + i), buf.obs.data());
      line[i] = {in.obj[3 * i], in.obj[3 * i + 1], in.goal[3 * i], in.goal[3 * i + 1]};
    }
    for (int s = 0; s < d->spec().max_episode_steps; ++s) {
      d->demonstrate(0, m, buf.act.data());
      // The whole range steps (worlds step whole); an ended episode's later steps are ignored.
      d->step(0, m, buf.act.data(), buf.obs.data(), buf.rew.data(), buf.term.data(),
              buf.trunc.data());
      for (int i = 0; i < m; ++i) {
        if (done[i]) continue;
        const float* o = &in.obj[3 * i];
        const float* g = &in.grip[3 * i];
        const double speed = std::hypot(in.obj_vel[3 * i], in.obj_vel[3 * i + 1]);
        // Released: moving, and clear of the jaw (puck radius + finger half-thickness + a margin).
        if (release[i] < 0 && speed > 0.1 && std::hypot(o[0] - g[0], o[1] - g[1]) > 0.06) {
          release[i] = speed;
        }
        if (buf.term[i] || buf.trunc[i]) {
          done[i] = 1;
          fell += buf.term[i];
          end[i] = {o[0], o[1]};
          double info[4];
          d->episode_info(i, info);
          succeeded[i] = info[0] > 0.5;
        }
      }
    }
    for (int i = 0; i < m; ++i) {
      ++total;
      if (release[i] > 0) {
        release_speed += release[i];
        ++released;
      }
      if (succeeded[i]) {
        ++success;
        continue;
      }
      const auto& [ox, oy, gx, gy] = line[i];
      const double len = std::hypot(gx - ox, gy - oy);
      const double ux = (gx - ox) / len, uy = (gy - oy) / len;
      const double ex = end[i][0] - gx, ey = end[i][1] - gy;
      const double along = ex * ux + ey * uy, across = -ex * uy + ey * ux;
      if (std::fabs(across) > std::fabs(along)) {
        ++beside;
      } else if (along < 0) {
        ++short_of;
      } else {
        ++beyond;
      }
    }
  }
  std::printf(
      "slide push script: episodes=%d success=%.3f short=%.3f beyond=%.3f beside=%.3f "
      "off_table=%d release_speed=%.3f m/s (%d released)\n",
      total, double(success) / total, double(short_of) / total, double(beyond) / total,
      double(beside) / total, fell, released ? release_speed / released : 0.0, released);
}

}  // namespace

int main(int argc, char** argv) {
  try {
    if (argc >= 2 && std::string(argv[1]) == "calibrate") {
      std::string pp, sl;
      for (int k = 2; k < argc; ++k) {
        const std::string a = argv[k];
        if (a.rfind("pickplace_model=", 0) == 0) pp = a.substr(16);
        if (a.rfind("slide_model=", 0) == 0) sl = a.substr(12);
      }
      calibrate(pp, sl);
      return 0;
    }
    if (argc >= 4 && std::string(argv[1]) == "speed") {
      Options o(argc, argv, 4);
      const int n = o.integer("n", 1024), threads = o.integer("threads", 2);
      const int steps = o.integer("steps", 100);
      speed(argv[2], argv[3], n, threads, steps, o.domain());
      return 0;
    }
    if (argc >= 2 && std::string(argv[1]) == "slide_failures") {
      Options o(argc, argv, 2);
      const int episodes = o.integer("episodes", 1000);
      const uint64_t seed = o.seed(1);
      slide_failures(episodes, seed, o.domain());
      return 0;
    }
    if (argc >= 4 && std::string(argv[1]) == "eval") {
      Options o(argc, argv, 4);
      const int episodes = o.integer("episodes", 1000), threads = o.integer("threads", 2);
      const uint64_t seed = o.seed(1);
      eval(argv[2], argv[3], episodes, seed, threads, o.domain());
      return 0;
    }
    std::fprintf(stderr,
                 "usage: arm_fidelity calibrate | eval <pickplace|slide> "
                 "<demonstrator|random|idle> [episodes=N seed=S threads=T key=value...] | speed "
                 "<pickplace|slide> <demonstrator|random|idle> [n=N threads=T steps=S "
                 "key=value...]\n");
    return 2;
  } catch (const std::exception& e) {
    std::fprintf(stderr, "error: %s\n", e.what());
    return 1;
  }
}
