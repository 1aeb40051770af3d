// The MPI world communicator (built only when CMake found MPI).
#include <mpi.h>

#include <cstdlib>
#include <mutex>
#include <stdexcept>
#include <string>
#include <vector>

#include "parallel/communicator.h"

namespace tp {

namespace {

void check(int rc, const char* what) {
  if (rc == MPI_SUCCESS) return;
  char msg[MPI_MAX_ERROR_STRING];
  int len = 0;
  MPI_Error_string(rc, msg, &len);
  throw std::runtime_error(std::string("MPI ") + what + " failed: " + std::string(msg, len));
}

// Set once MPI_Finalize ran: MPI cannot be initialised again in the same process.
bool finalised = false;

// Sums are not MPI_Allreduce with MPI_SUM: its reduction order (and so the rounding) is the
// implementation's choice and may change with the message size, the rank count or the network,
// which would break "same np and seed, same bits". Each element is instead summed in rank order
// 0..K-1 in double and rounded once, by one rank: a reduce-scatter (rank r receives every rank's
// copy of chunk r of the buffer and sums it) then an all-gather of the summed chunks, so each
// rank sends and receives about 2 (K - 1) / K buffers whatever K is. The older form, every rank
// gathering all K buffers and summing all of them, received (K - 1) buffers per rank; it gives
// the same bits and is kept for buffers too small to be worth two collectives and for
// comparison (TP_ALLREDUCE=gather, bench/ppo_mpi_bench).
class MpiWorld final : public Communicator {
 public:
  MpiWorld() {
    int init = 0;
    check(MPI_Initialized(&init), "MPI_Initialized");
    if (!init) {
      // A rank waiting in a collective gives its core away (sched_yield) instead of spinning on
      // it, unless the user set Open MPI's parameter: in a run only rank 0 evaluates and writes
      // the store while the others wait, every rank has a thread pool of its own, and on a
      // shared machine a spinning rank takes the core the rank it waits for needs (measured on
      // 2 busy cores: PPO updates 2.6 times faster). Other MPIs ignore the variable.
      setenv("OMPI_MCA_mpi_yield_when_idle", "1", 0);
      check(MPI_Init(nullptr, nullptr), "MPI_Init");
      owns_ = true;
    }
    // Errors come back as codes (and exceptions here) instead of aborting the job unexplained.
    MPI_Comm_set_errhandler(MPI_COMM_WORLD, MPI_ERRORS_RETURN);
    check(MPI_Comm_rank(MPI_COMM_WORLD, &rank_), "MPI_Comm_rank");
    check(MPI_Comm_size(MPI_COMM_WORLD, &size_), "MPI_Comm_size");
  }
  ~MpiWorld() override {
    int fin = 0;
    MPI_Finalized(&fin);
    if (owns_ && !fin) MPI_Finalize();
    finalised = true;
  }

  int rank() const override { return rank_; }
  int size() const override { return size_; }

  void allreduce_sum(std::span<double> v) override { sum_in_rank_order(v, MPI_DOUBLE, gd_); }
  void allreduce_sum(std::span<float> v) override { sum_in_rank_order(v, MPI_FLOAT, gf_); }

  void allgather(std::span<const double> mine, std::span<double> all) override {
    if (all.size() != mine.size() * size_t(size_))
      throw std::invalid_argument("allgather: the output must hold size() * input elements");
    check(MPI_Allgather(mine.data(), int(mine.size()), MPI_DOUBLE, all.data(), int(mine.size()),
                        MPI_DOUBLE, MPI_COMM_WORLD),
          "MPI_Allgather");
  }

  std::vector<std::vector<uint8_t>> allgather_bytes(std::span<const uint8_t> mine) override {
    const uint64_t n = mine.size();
    if (n > uint64_t(1) << 31) throw std::invalid_argument("allgather_bytes: buffer too large");
    std::vector<uint64_t> sizes(size_);
    check(MPI_Allgather(&n, 1, MPI_UINT64_T, sizes.data(), 1, MPI_UINT64_T, MPI_COMM_WORLD),
          "MPI_Allgather");
    std::vector<int> counts(size_), offsets(size_);
    uint64_t total = 0;
    for (int k = 0; k < size_; ++k) {
      counts[k] = int(sizes[k]);
      offsets[k] = int(total);
      total += sizes[k];
    }
    if (total > uint64_t(1) << 31) throw std::invalid_argument("allgather_bytes: too much data");
    std::vector<uint8_t> all(total);
    check(MPI_Allgatherv(mine.data(), int(n), MPI_BYTE, all.data(), counts.data(), offsets.data(),
                         MPI_BYTE, MPI_COMM_WORLD),
          "MPI_Allgatherv");
    std::vector<std::vector<uint8_t>> out(size_);
    for (int k = 0; k < size_; ++k)
      out[k].assign(all.begin() + offsets[k], all.begin() + offsets[k] + counts[k]);
    return out;
  }

  void broadcast(std::span<uint8_t> bytes) override {
    check(MPI_Bcast(bytes.data(), int(bytes.size()), MPI_BYTE, 0, MPI_COMM_WORLD), "MPI_Bcast");
  }
  void barrier() override { check(MPI_Barrier(MPI_COMM_WORLD), "MPI_Barrier"); }

 private:
  template <class T>
  void sum_in_rank_order(std::span<T> v, MPI_Datatype type, std::vector<T>& buf) {
    if (size_ == 1 || v.empty()) return;
    const size_t n = v.size();
    if (n > size_t(1) << 30) throw std::invalid_argument("allreduce_sum: buffer too large");
    if (!gather_all_ && n >= kScatterFrom) {
      reduce_scatter_then_gather(v, type, buf);
      return;
    }
    buf.resize(n * size_t(size_));
    check(MPI_Allgather(v.data(), int(n), type, buf.data(), int(n), type, MPI_COMM_WORLD),
          "MPI_Allgather");
    for (size_t i = 0; i < n; ++i) {
      double s = 0;  // double for floats too: one rounding at the end
      for (int k = 0; k < size_; ++k) s += double(buf[size_t(k) * n + i]);
      v[i] = static_cast<T>(s);
    }
  }

  // Chunk k of an n-element buffer: [k n / K, (k + 1) n / K).
  template <class T>
  void reduce_scatter_then_gather(std::span<T> v, MPI_Datatype type, std::vector<T>& buf) {
    const size_t n = v.size(), K = size_t(size_);
    counts_.resize(K);
    offsets_.resize(K);
    for (size_t k = 0; k < K; ++k) {
      offsets_[k] = int(k * n / K);
      counts_[k] = int((k + 1) * n / K) - offsets_[k];
    }
    const int mine = counts_[size_t(rank_)];
    recv_counts_.assign(K, mine);
    recv_offsets_.resize(K);
    for (size_t k = 0; k < K; ++k) recv_offsets_[k] = int(k) * mine;
    buf.resize(size_t(mine) * K);
    check(MPI_Alltoallv(v.data(), counts_.data(), offsets_.data(), type, buf.data(),
                        recv_counts_.data(), recv_offsets_.data(), type, MPI_COMM_WORLD),
          "MPI_Alltoallv");
    T* out = v.data() + offsets_[size_t(rank_)];
    for (int i = 0; i < mine; ++i) {
      double s = 0;  // rank order, in double, one rounding: as the gathering form
      for (size_t k = 0; k < K; ++k) s += double(buf[k * size_t(mine) + size_t(i)]);
      out[i] = static_cast<T>(s);
    }
    check(MPI_Allgatherv(MPI_IN_PLACE, 0, type, v.data(), counts_.data(), offsets_.data(), type,
                         MPI_COMM_WORLD),
          "MPI_Allgatherv");
  }

  // Below this many elements one gathering collective beats two (latency, not bandwidth).
  static constexpr size_t kScatterFrom = 4096;

  int rank_ = 0, size_ = 1;
  bool owns_ = false;
  bool gather_all_ = [] {
    const char* a = std::getenv("TP_ALLREDUCE");
    if (!a || std::string(a) == "reduce_scatter") return false;
    if (std::string(a) == "gather") return true;
    throw std::runtime_error(std::string("TP_ALLREDUCE=") + a +
                             " is not one of reduce_scatter (default), gather");
  }();
  std::vector<int> counts_, offsets_, recv_counts_, recv_offsets_;
  std::vector<double> gd_;
  std::vector<float> gf_;
};

}  // namespace

void mpi_abort(int code) {
  int init = 0, fin = 0;
  MPI_Initialized(&init);
  MPI_Finalized(&fin);
  if (init && !fin) MPI_Abort(MPI_COMM_WORLD, code);
  std::exit(code);  // MPI was never started (or already ended): this process is the whole job
}

bool mpi_built() {
  return true;
}

std::shared_ptr<Communicator> mpi_world() {
  static std::mutex mu;
  static std::weak_ptr<Communicator> world;
  std::lock_guard lock(mu);
  if (auto w = world.lock()) return w;
  if (finalised) throw std::runtime_error("MPI was finalised; it cannot be started again");
  auto w = std::make_shared<MpiWorld>();
  world = w;
  return w;
}

}  // namespace tp
