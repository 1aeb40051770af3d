// PPO timing workloads measured exactly as the PyTorch peer measures them (same shapes and steps).
#include "bench/timing/ppo_bench.h"

#include <sys/resource.h>
#include <sys/times.h>
#include <unistd.h>

#include <Eigen/Core>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "batch/thread_pool.h"
#include "bench/timing/bench_timing.h"
#include "core/rng.h"
#include "learners/gemm.h"
#include "learners/ppo.h"

namespace tp {

const char* build_isa() {
#if defined(__AVX512F__)
  return "avx512";
#elif defined(__AVX2__) && defined(__FMA__)
  return "avx2+fma";
#elif defined(__AVX2__)
  return "avx2";
#elif defined(__AVX__)
  return "avx";
#else
  return "sse2";
#endif
}

namespace {

using bench::LoadMeter;
using bench::median;
using bench::process_cpu_seconds;
using bench::seconds_since;
using bench::wait_idle;

struct Workload {
  std::string tag;
  int obs, act;
  std::vector<int> hidden;
  int batch, mb, epochs;
  double lr, clip, ent;
  bool fwd, upd;
  int reps_upd;
};

// The widths of the workload's actor and critic, as blas_mlp_gflops takes them.
std::vector<std::vector<int>> workload_nets(const Workload& w) {
  std::vector<int> actor{w.obs}, critic{w.obs};
  for (int h : w.hidden) actor.push_back(h), critic.push_back(h);
  actor.push_back(w.act);
  critic.push_back(1);
  return {actor, critic};
}

void run_workload(const Workload& w, const PpoBenchOptions& opt, Precision precision,
                  ThreadPool& pool, std::FILE* out) {
  PpoDef d;
  d.net.precision = precision;
  d.net.obs_dim = w.obs;
  d.net.act_dim = w.act;
  d.net.hidden = w.hidden;
  d.net.shared = opt.shared;
  d.net.normalize_obs = false;
  d.net.seed = opt.seed;
  d.seed = opt.seed;
  d.lr = w.lr;
  d.loss.clip = w.clip;
  d.loss.ent_coef = w.ent;
  d.vf_coef = 0.5;
  d.max_grad_norm = 0.5;
  d.adam_eps = 1e-5;
  d.epochs = w.epochs;
  d.minibatch = w.mb;
  d.value_loss = ValueLoss::clipped;
  d.normalize_reward = false;
  Ppo ppo(d, 1, &pool);
  ActorCritic& pi = ppo.policy();
  const std::string suffix =
      std::string(opt.shared ? "_shared" : "") + (precision == Precision::bf16 ? "_bf16" : "");
  const double fwd_flops = pi.forward_flops(), fb_flops = pi.train_flops();
  std::fprintf(out,
               "# net %s: obs=%d act=%d params=%zu gemm_flop_per_sample fwd=%.0f fwd+bwd=%.0f "
               "(arch=%s)\n",
               w.tag.c_str(), w.obs, w.act, pi.params().size(), fwd_flops, fb_flops,
               opt.shared ? "shared" : "separate");
  std::fflush(out);

  const int B = w.batch;
  SyntheticPpoBatch data = make_synthetic_ppo_batch(pi, B, opt.seed);
  const std::vector<float>& obs = data.obs;
  std::vector<float>& noise = data.noise;
  LoadMeter meter;
  if (w.fwd) {
    wait_idle(opt.wait_idle, out);
    // Noise is drawn inside the timed region, as torch.randn_like is in the peer.
    Rng nrng = Rng::stream(opt.seed, 7, 7);
    std::vector<float> a2(data.act.size()), lp2(B), v2(B);
    auto once = [&] {
      for (auto& x : noise) x = float(nrng.normal());
      pi.act(obs.data(), B, noise.data(), false, a2.data(), lp2.data(), v2.data());
    };
    auto t = std::chrono::steady_clock::now();
    once();
    const double first = seconds_since(t);
    const int reps = std::max(opt.reps_fwd, int(std::ceil(1.0 / std::max(first, 1e-4))));
    std::vector<double> times;
    meter.start();
    const double cpu0 = process_cpu_seconds();
    for (int r = 0; r < reps; ++r) {
      t = std::chrono::steady_clock::now();
      once();
      times.push_back(seconds_since(t));
    }
    const double load = meter.stop();
    const double cpu = (process_cpu_seconds() - cpu0) / reps;
    const double med = median(times), best = *std::min_element(times.begin(), times.end());
    // The same products through the BLAS alone (separate networks only: the shared trunk's
    // lanes split columns instead).
    const double gemm =
        opt.shared ? 0.0 : blas_mlp_gflops(workload_nets(w), B, pool, reps, precision);
    const double gflops = fwd_flops * B / med / 1e9;
    std::fprintf(out,
                 "taskphase_fwd_%s_b%d%s samples_per_s=%.6g ms_per_batch=%.6g "
                 "best_samples_per_s=%.6g gflop_per_s=%.6g other_load_cores=%.6g reps=%d "
                 "cpu_ms_per_batch=%.6g",
                 w.tag.c_str(), B, suffix.c_str(), B / med, med * 1e3, B / best, gflops, load, reps,
                 cpu * 1e3);
    if (gemm > 0)
      std::fprintf(out, " gemm_only_gflop_per_s=%.6g of_gemm_only=%.4g", gemm, gflops / gemm);
    std::fprintf(out, "\n");
    std::fflush(out);
  }
  if (w.upd) {
    const PpoBatch b = data.rows(0, B);
    wait_idle(opt.wait_idle, out);
    const PpoStats warm = ppo.train(b);  // untimed warm-up; its result is the checksum
    const double chk = pi.checksum();
    std::vector<double> times;
    meter.start();
    const double cpu0 = process_cpu_seconds();
    for (int r = 0; r < w.reps_upd; ++r) {
      auto t = std::chrono::steady_clock::now();
      ppo.train(b);
      times.push_back(seconds_since(t));
    }
    const double load = meter.stop();
    const double cpu = (process_cpu_seconds() - cpu0) / w.reps_upd;
    const double med = median(times), best = *std::min_element(times.begin(), times.end());
    const double processed = double(w.epochs) * B;
    std::fprintf(out,
                 "taskphase_ppo_update_%s_b%d_mb%d_e%d%s samples_per_s=%.6g s_per_update=%.6g "
                 "best_samples_per_s=%.6g gflop_per_s=%.6g minibatch_steps_per_s=%.6g "
                 "other_load_cores=%.6g reps=%d checksum=%.10e warmup_loss=%.6e "
                 "cpu_s_per_update=%.6g\n",
                 w.tag.c_str(), B, w.mb, w.epochs, suffix.c_str(), processed / med, med,
                 processed / best, fb_flops * processed / med / 1e9, processed / w.mb / med, load,
                 w.reps_upd, chk, warm.total_loss, cpu);
    std::fflush(out);
  }
}

}  // namespace

double blas_mlp_gflops(const std::vector<std::vector<int>>& nets, int batch, ThreadPool& pool,
                       int reps, Precision precision) {
  if (nets.empty() || batch < 1 || reps < 1)
    throw std::invalid_argument("blas_mlp_gflops: needs a network, batch >= 1 and reps >= 1");
  struct Net {
    std::vector<int> dims;
    std::vector<std::vector<float>> weights;
    std::vector<float> ping, pong;
  };
  std::vector<Net> ws(nets.size());
  Rng rng = Rng::stream(1, 2, 3);
  double flops = 0;
  for (size_t k = 0; k < nets.size(); ++k) {
    Net& n = ws[k];
    n.dims = nets[k];
    if (n.dims.size() < 2) throw std::invalid_argument("blas_mlp_gflops: a network needs 2 widths");
    for (int d : n.dims)
      if (d < 1 || d > 65536)
        throw std::invalid_argument("blas_mlp_gflops: widths must be in [1, 65536]");
    const int widest = *std::max_element(n.dims.begin(), n.dims.end());
    for (size_t l = 0; l + 1 < n.dims.size(); ++l) {
      n.weights.emplace_back(size_t(n.dims[l]) * n.dims[l + 1]);
      for (auto& x : n.weights.back()) x = float(rng.normal() * 0.05);
      flops += 2.0 * n.dims[l] * n.dims[l + 1] * batch;
    }
    n.ping.resize(size_t(widest) * batch);
    n.pong.resize(size_t(widest) * batch);
    for (auto& x : n.ping) x = float(rng.normal());
  }
  auto lane = [&](size_t k) {
    Net& n = ws[k];
    float* in = n.ping.data();
    float* out = n.pong.data();
    for (size_t l = 0; l + 1 < n.dims.size(); ++l) {
      const int ni = n.dims[l], no = n.dims[l + 1];
      gemm(precision, false, false, no, batch, ni, n.weights[l].data(), no, in, ni, out, no);
      std::swap(in, out);
    }
  };
  double best = 1e300;
  for (int r = 0; r <= reps; ++r) {  // the first is a warm-up
    const auto t = std::chrono::steady_clock::now();
    if (pool.size() > 1 && ws.size() > 1) {
      pool.parallel_for(int(ws.size()), 1, [&](int, int b, int e) {
        for (int k = b; k < e; ++k) lane(size_t(k));
      });
    } else {
      for (size_t k = 0; k < ws.size(); ++k) lane(k);
    }
    if (r > 0) best = std::min(best, seconds_since(t));
  }
  return flops / best / 1e9;
}

SyntheticPpoBatch make_synthetic_ppo_batch(ActorCritic& pi, int B, uint64_t seed) {
  SyntheticPpoBatch d;
  d.obs_dim = pi.obs_dim();
  d.act_dim = pi.act_dim();
  Rng rng = Rng::stream(seed, uint64_t(B), 1);
  d.obs.resize(size_t(B) * d.obs_dim);
  d.noise.resize(size_t(B) * d.act_dim);
  d.act.resize(size_t(B) * d.act_dim);
  d.logp.resize(B);
  d.val.resize(B);
  d.adv.resize(B);
  d.ret.resize(B);
  for (auto& x : d.obs) x = float(rng.normal());
  for (auto& x : d.noise) x = float(rng.normal());
  pi.act(d.obs.data(), B, d.noise.data(), false, d.act.data(), d.logp.data(), d.val.data());
  for (int i = 0; i < B; ++i) {
    d.adv[i] = float(rng.normal());
    d.ret[i] = d.val[i] + d.adv[i];
  }
  return d;
}

PpoBatch SyntheticPpoBatch::rows(int begin, int count) const {
  PpoBatch b;
  b.B = count;
  b.obs = obs.data() + size_t(begin) * obs_dim;
  b.act = act.data() + size_t(begin) * act_dim;
  b.logp = logp.data() + begin;
  b.values = val.data() + begin;
  b.adv = adv.data() + begin;
  b.ret = ret.data() + begin;
  return b;
}

void run_ppo_bench(const PpoBenchOptions& opt, std::FILE* out) {
  ThreadPool pool(opt.threads);
  std::fprintf(out,
               "# taskphase_ppo_bench threads=%d isa=%s gemm=%s eigen=%d.%d.%d float32 "
               "lanes=%s malloc=mallopt thp=madvise bf16=%s\n",
               opt.threads, build_isa(), gemm_backend().c_str(), EIGEN_WORLD_VERSION,
               EIGEN_MAJOR_VERSION, EIGEN_MINOR_VERSION,
               opt.shared ? "column-halves" : "actor|critic",
               bf16_available() ? "onednn:avx512_bf16" : "unavailable");
  std::fflush(out);
  std::vector<Workload> ws;
  if (opt.tank_forward || opt.tank_update)
    ws.push_back({"512x512",
                  64,
                  3,
                  {512, 512},
                  20480,
                  2048,
                  4,
                  3e-5,
                  0.3,
                  0.005,
                  opt.tank_forward,
                  opt.tank_update,
                  opt.reps_update});
  if (opt.arm)
    ws.push_back({"256x256x256",
                  28,
                  4,
                  {256, 256, 256},
                  1024,
                  256,
                  10,
                  3e-4,
                  0.2,
                  0.0,
                  true,
                  true,
                  opt.reps_fetch});
  for (const auto& w : ws)
    for (Precision p : opt.precisions) run_workload(w, opt, p, pool, out);
}

}  // namespace tp
