// Persistent worker threads with one contiguous range per worker and a generation counter.
#include "batch/thread_pool.h"

#include <pmmintrin.h>
#include <xmmintrin.h>
#include <algorithm>
#include <stdexcept>

namespace tp {
namespace {

// Denormals make some physics and network kernels 10-100x slower; the setting is per thread and
// deterministic (flush-to-zero gives the same bits on every run), so every worker sets it.
void flush_denormals() {
  _MM_SET_FLUSH_ZERO_MODE(_MM_FLUSH_ZERO_ON);
  _MM_SET_DENORMALS_ZERO_MODE(_MM_DENORMALS_ZERO_ON);
}

}  // namespace

ThreadPool::ThreadPool(int threads) : threads_(threads) {
  if (threads < 1 || threads > 256) {
    throw std::invalid_argument("config key 'threads' = " + std::to_string(threads) +
                                " is out of range; allowed [1, 256]");
  }
  flush_denormals();
  ranges_.resize(threads_);
  for (int w = 1; w < threads_; ++w) workers_.emplace_back([this, w] { worker_loop(w); });
}

ThreadPool::~ThreadPool() {
  {
    std::lock_guard<std::mutex> lock(mu_);
    stop_ = true;
  }
  start_cv_.notify_all();
  for (auto& t : workers_) t.join();
}

void ThreadPool::worker_loop(int worker) {
  flush_denormals();
  uint64_t seen = 0;
  for (;;) {
    const std::function<void(int, int, int)>* job;
    std::pair<int, int> range;
    {
      std::unique_lock<std::mutex> lock(mu_);
      start_cv_.wait(lock, [&] { return stop_ || generation_ != seen; });
      if (stop_) return;
      seen = generation_;
      job = job_;
      range = ranges_[worker];
    }
    std::exception_ptr err;
    if (range.first < range.second) {
      try {
        (*job)(worker, range.first, range.second);
      } catch (...) {
        err = std::current_exception();
      }
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      if (err && !error_) error_ = err;
      if (--pending_ == 0) done_cv_.notify_one();
    }
  }
}

void ThreadPool::parallel_for(int n, int align, const std::function<void(int, int, int)>& fn,
                              int grain) {
  if (n <= 0) return;
  align = std::max(align, 1);
  const int units = (n + align - 1) / align;
  const int used = std::min({threads_, units, std::max(1, n / std::max(grain, 1))});
  // Split units as evenly as possible; worker w gets a contiguous block.
  std::vector<std::pair<int, int>> split(threads_, {0, 0});
  for (int w = 0, start = 0; w < used; ++w) {
    const int count = units / used + (w < units % used ? 1 : 0);
    split[w] = {std::min(start * align, n), std::min((start + count) * align, n)};
    start += count;
  }
  if (used == 1) {
    fn(0, 0, n);
    return;
  }
  {
    std::lock_guard<std::mutex> lock(mu_);
    job_ = &fn;
    ranges_ = split;
    pending_ = threads_ - 1;
    error_ = nullptr;
    ++generation_;
  }
  start_cv_.notify_all();
  std::exception_ptr own;
  try {
    fn(0, split[0].first, split[0].second);
  } catch (...) {
    own = std::current_exception();
  }
  std::exception_ptr err;
  {
    std::unique_lock<std::mutex> lock(mu_);
    done_cv_.wait(lock, [&] { return pending_ == 0; });
    err = error_;
    job_ = nullptr;
  }
  if (own) std::rethrow_exception(own);
  if (err) std::rethrow_exception(err);
}

}  // namespace tp
