// Timing helpers shared by the learners' benchmarks: the other-load meter, waiting for a quiet
// machine, CPU seconds and medians (the PyTorch peers measure the same way).
#pragma once

#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <fstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "learners/gemm.h"

namespace tp::bench {

// The precisions a benchmark's --precision P runs: fp32 alone, or fp32 then bf16 (side by side,
// one sitting). Throws std::runtime_error naming the choices, or why bf16 cannot run here.
inline std::vector<Precision> precisions_to_run(const std::string& p) {
  if (p == "fp32") return {Precision::fp32};
  if (p != "bf16") throw std::runtime_error("--precision must be fp32 or bf16 (got " + p + ")");
  check_precision(Precision::bf16);
  return {Precision::fp32, Precision::bf16};
}

// CPU (in cores) used by other processes while a section runs: total busy time from /proc/stat
// minus this process's own user+system time (the peer script's method).
class LoadMeter {
 public:
  void start() {
    t0_ = now();
    read_stat(busy0_);
    own0_ = own();
  }
  double stop() const {
    const double dt = now() - t0_;
    double busy1;
    read_stat(busy1);
    const double other = (busy1 - busy0_) - (own() - own0_);
    return dt > 0 ? std::max(0.0, other / dt) : 0.0;
  }

 private:
  static double now() {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  static void read_stat(double& busy) {
    std::ifstream f("/proc/stat");
    std::string cpu;
    long long v[8] = {0};
    f >> cpu;
    for (auto& x : v) f >> x;
    long long total = 0;
    for (auto x : v) total += x;
    busy = double(total - v[3] - v[4]) / double(sysconf(_SC_CLK_TCK));
  }
  static double own() {
    rusage ru{};
    getrusage(RUSAGE_SELF, &ru);
    return ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
           ru.ru_stime.tv_usec * 1e-6;
  }
  double t0_ = 0, busy0_ = 0, own0_ = 0;
};

// Waits up to max_s seconds for other load below 0.15 cores; warns if it never came.
inline void wait_idle(double max_s, std::FILE* out) {
  if (max_s <= 0) return;
  const auto t0 = std::chrono::steady_clock::now();
  double load = 0;
  while (std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count() < max_s) {
    LoadMeter m;
    m.start();
    std::this_thread::sleep_for(std::chrono::seconds(1));
    load = m.stop();
    if (load < 0.15) return;
  }
  std::fprintf(out, "# warning: machine still busy before section (other_load_cores=%.2f)\n", load);
}

// CPU seconds (user + system) used by this process so far.
inline double process_cpu_seconds() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return ru.ru_utime.tv_sec + ru.ru_utime.tv_usec * 1e-6 + ru.ru_stime.tv_sec +
         ru.ru_stime.tv_usec * 1e-6;
}

inline double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

inline double median(std::vector<double> v) {
  std::sort(v.begin(), v.end());
  const size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

}  // namespace tp::bench
