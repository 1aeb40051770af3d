// A persistent pool of worker threads that splits an index range into contiguous blocks.
#pragma once

#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace tp {

// Workers sleep between dispatches; a dispatch hands each worker one contiguous range, so there
// are no per-instance queues and no work stealing (which would make timing, not results, vary).
// The calling thread does the first range itself.
class ThreadPool {
 public:
  explicit ThreadPool(int threads);
  ~ThreadPool();
  ThreadPool(const ThreadPool&) = delete;
  ThreadPool& operator=(const ThreadPool&) = delete;

  int size() const { return threads_; }

  // Calls fn(worker, begin, end) over [0, n) split into at most size() contiguous ranges whose
  // bounds are multiples of `align` (except the end) and that hold at least `grain` indices
  // (n < 2 * grain runs on the calling thread alone: waking a worker costs about 10 us, more than
  // a cheap range takes). Blocks until all ranges are done. An exception thrown by any range is
  // rethrown here after every worker has finished.
  void parallel_for(int n, int align, const std::function<void(int worker, int begin, int end)>& fn,
                    int grain = 1);

 private:
  void worker_loop(int worker);

  int threads_;
  std::vector<std::thread> workers_;
  std::mutex mu_;
  std::condition_variable start_cv_, done_cv_;
  const std::function<void(int, int, int)>* job_ = nullptr;
  std::vector<std::pair<int, int>> ranges_;
  uint64_t generation_ = 0;
  int pending_ = 0;
  bool stop_ = false;
  std::exception_ptr error_;
};

}  // namespace tp
