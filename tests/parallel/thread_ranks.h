// K communicators over the threads of one process, so data-parallel code is tested without MPI.
#pragma once

#include <barrier>
#include <cstring>
#include <functional>
#include <memory>
#include <thread>
#include <vector>

#include "parallel/communicator.h"

namespace tp::testing {

// Every collective meets at a barrier: each rank publishes a pointer to its buffer, all read
// every buffer, and a second barrier keeps the buffers alive until all have read. Sums run in
// rank order in double, as the MPI communicator's.
class ThreadRanks {
 public:
  explicit ThreadRanks(int K) : bar_(K), slots_(K) {
    for (int k = 0; k < K; ++k) ranks_.push_back(std::make_unique<Rank>(this, k));
  }
  int size() const { return static_cast<int>(ranks_.size()); }
  // Runs fn(rank, communicator) on one thread per rank and joins them.
  void run(const std::function<void(int, Communicator&)>& fn) {
    std::vector<std::thread> threads;
    for (int k = 0; k < size(); ++k) threads.emplace_back([&, k] { fn(k, *ranks_[k]); });
    for (auto& t : threads) t.join();
  }

 private:
  class Rank final : public Communicator {
   public:
    Rank(ThreadRanks* owner, int k) : o_(owner), k_(k) {}
    int rank() const override { return k_; }
    int size() const override { return o_->size(); }
    void allreduce_sum(std::span<double> v) override { sum(v); }
    void allreduce_sum(std::span<float> v) override { sum(v); }
    void allgather(std::span<const double> mine, std::span<double> all) override {
      publish(mine.data());
      for (int r = 0; r < size(); ++r)
        std::memcpy(&all[r * mine.size()], o_->slots_[r], sizeof(double) * mine.size());
      o_->bar_.arrive_and_wait();
    }
    std::vector<std::vector<uint8_t>> allgather_bytes(std::span<const uint8_t> mine) override {
      publish(&mine);
      std::vector<std::vector<uint8_t>> out;
      for (int r = 0; r < size(); ++r) {
        const auto* s = static_cast<const std::span<const uint8_t>*>(o_->slots_[r]);
        out.emplace_back(s->begin(), s->end());
      }
      o_->bar_.arrive_and_wait();
      return out;
    }
    void broadcast(std::span<uint8_t> bytes) override {
      publish(bytes.data());
      if (k_ != 0) std::memcpy(bytes.data(), o_->slots_[0], bytes.size());
      o_->bar_.arrive_and_wait();
    }
    void barrier() override { o_->bar_.arrive_and_wait(); }

   private:
    void publish(const void* p) {
      o_->slots_[k_] = p;
      o_->bar_.arrive_and_wait();
    }
    template <class T>
    void sum(std::span<T> v) {
      publish(v.data());
      std::vector<T> out(v.size());
      for (size_t i = 0; i < v.size(); ++i) {
        double s = 0;
        for (int r = 0; r < size(); ++r) s += double(static_cast<const T*>(o_->slots_[r])[i]);
        out[i] = static_cast<T>(s);
      }
      o_->bar_.arrive_and_wait();
      std::copy(out.begin(), out.end(), v.begin());
    }
    ThreadRanks* o_;
    int k_;
  };

  std::barrier<> bar_;
  std::vector<const void*> slots_;
  std::vector<std::unique_ptr<Rank>> ranks_;
};

}  // namespace tp::testing
