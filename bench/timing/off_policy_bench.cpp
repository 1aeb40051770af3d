// The DDPG/TD3 update timed on synthetic batches, as the PyTorch peer times its own.
#include "bench/timing/off_policy_bench.h"

#include <chrono>
#include <string>
#include <vector>

#include "bench/timing/bench_timing.h"
#include "core/rng.h"
#include "learners/ddpg.h"
#include "learners/hindsight.h"

namespace tp {
namespace {

struct Workload {
  std::string name;
  DdpgDef def;
  int batch, demo;
};

// Matrix-product FLOPs of one update: targets (actor' and every critic' forward), every critic's
// forward and backward (2 products), and the actor step: Q-filter forward on the demonstration
// rows, actor forward, Q1 forward and backward with the input gradient (3 products), actor
// backward without the input gradient (the first layer's input gradient is skipped).
double update_flops(const Workload& w) {
  const DdpgDef& d = w.def;
  const MlpShape a{d.obs_dim, d.hidden, d.act_dim, d.activation, false};
  const MlpShape q{d.obs_dim + d.act_dim, d.hidden, 1, d.activation, false};
  const double B = w.batch, fa = a.forward_flops(), fq = q.forward_flops();
  const int critics = d.twin ? 2 : 1;
  const double first_q = 2.0 * q.layer_in(0) * q.layer_out(0);
  const double first_a = 2.0 * a.layer_in(0) * a.layer_out(0);
  double f = B * (fa + critics * fq);          // targets
  f += critics * B * (fq + 2 * fq - first_q);  // critic steps (no input gradient)
  const double actor = B * (fa + fq + 2 * fq + 2 * fa - first_a) + w.demo * fq;
  return f + actor / d.policy_delay;
}

void run_workload(Workload w, Precision precision, const OffPolicyBenchOptions& opt,
                  std::FILE* out) {
  w.def.precision = precision;
  if (precision == Precision::bf16) w.name += "_bf16";
  Ddpg ddpg(w.def);
  DdpgBatch b;
  resize_batch(b, w.batch, w.def.obs_dim, w.def.act_dim);
  b.demo = w.demo;
  Rng r(opt.seed);
  for (float& v : b.obs) v = float(r.uniform(-1, 1));
  for (float& v : b.next_obs) v = float(r.uniform(-1, 1));
  for (float& v : b.act) v = float(r.uniform(-1, 1));
  for (float& v : b.reward) v = r.uniform() < 0.1 ? 1.0f : 0.0f;
  for (auto& t : b.terminal) t = 0;
  bench::wait_idle(opt.wait_idle, out);
  for (int k = 0; k < 3; ++k) ddpg.update(b);  // warm-up: buffers sized, caches warm
  bench::LoadMeter meter;
  meter.start();
  std::vector<double> rates;
  for (int rep = 0; rep < opt.reps; ++rep) {
    const auto t0 = std::chrono::steady_clock::now();
    int n = 0;
    do {
      ddpg.update(b);
      ++n;
    } while (bench::seconds_since(t0) < opt.seconds);
    rates.push_back(n / bench::seconds_since(t0));
  }
  const double load = meter.stop();
  const double ups = bench::median(rates);
  std::fprintf(out,
               "taskphase_%s updates_per_s=%.2f samples_per_s=%.0f ms_per_update=%.3f "
               "gflop_per_s=%.1f other_load_cores=%.2f\n",
               w.name.c_str(), ups, ups * w.batch, 1e3 / ups, ups * update_flops(w) * 1e-9, load);
  std::fflush(out);
}

}  // namespace

void run_off_policy_bench(const OffPolicyBenchOptions& opt, std::FILE* out) {
  Workload td3{"td3_update_256x256x256_b256", {}, 256, 0};
  td3.def.obs_dim = 28;
  td3.def.act_dim = 4;
  td3.def.hidden = {256, 256, 256};
  td3.def.twin = true;
  td3.def.policy_delay = 2;
  td3.def.target_noise = 0.2;
  td3.def.gamma = 0.98;
  td3.def.seed = opt.seed;
  Workload her{"ddpg_her_update_256x256x256_b1024_d128", {}, 1024, 128};
  her.def.obs_dim = 28;
  her.def.act_dim = 4;
  her.def.hidden = {256, 256, 256};
  her.def.gamma = 0.98;
  her.def.polyak = 0.95;
  her.def.action_l2 = 1.0;
  her.def.target_low = 0;
  her.def.target_high = 50;
  her.def.q_coef = 0.001;
  her.def.bc_coef = 0.0078;
  her.def.q_filter = true;
  her.def.seed = opt.seed;
  for (const Workload& w : {td3, her})
    for (Precision p : opt.precisions) run_workload(w, p, opt, out);
}

}  // namespace tp
