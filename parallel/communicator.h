// The communicator learners use for data-parallel training: ranks, sums and broadcasts.
#pragma once

#include <cstdint>
#include <memory>
#include <span>
#include <vector>

namespace tp {

// The collective operations a data-parallel learner needs, with no MPI type in sight, so
// learners/ builds and runs the same with or without MPI. Every call is collective: each rank
// must make the same calls in the same order with spans of the same sizes.
class Communicator {
 public:
  virtual ~Communicator() = default;
  virtual int rank() const = 0;
  virtual int size() const = 0;
  // Element-wise sums over the ranks, in place; every rank receives the same bits. Sums are taken
  // in rank order 0..K-1 (floats accumulated in double and rounded once), so the result does not
  // depend on how the transport combines messages.
  virtual void allreduce_sum(std::span<double> v) = 0;
  virtual void allreduce_sum(std::span<float> v) = 0;
  // all receives every rank's `mine` one after another in rank order (all.size() = K *
  // mine.size()).
  virtual void allgather(std::span<const double> mine, std::span<double> all) = 0;
  // Every rank's `mine`, of any length, in rank order (e.g. episode records or checkpoint
  // states of different sizes).
  virtual std::vector<std::vector<uint8_t>> allgather_bytes(std::span<const uint8_t> mine) = 0;
  // Rank 0's bytes replace every other rank's.
  virtual void broadcast(std::span<uint8_t> bytes) = 0;
  virtual void barrier() = 0;
};

// Rank 0's `bytes`, of any length, replace every other rank's (its size is broadcast first).
void broadcast_bytes(Communicator& comm, std::vector<uint8_t>& bytes);

// One process alone: rank 0 of 1, every collective a no-op (allgather a copy).
class SingleProcess final : public Communicator {
 public:
  int rank() const override { return 0; }
  int size() const override { return 1; }
  void allreduce_sum(std::span<double>) override {}
  void allreduce_sum(std::span<float>) override {}
  void allgather(std::span<const double> mine, std::span<double> all) override;
  std::vector<std::vector<uint8_t>> allgather_bytes(std::span<const uint8_t> mine) override {
    return {std::vector<uint8_t>(mine.begin(), mine.end())};
  }
  void broadcast(std::span<uint8_t>) override {}
  void barrier() override {}
};

// The shared single-process communicator (the default of every learner).
Communicator& single_process();

// True when this build has MPI data-parallel training (CMake option TP_MPI).
bool mpi_built();
// The MPI world communicator; initialises MPI on the first call and finalises it when the last
// reference goes. Throws std::runtime_error when the build has no MPI.
std::shared_ptr<Communicator> mpi_world();

// The number of processes of the job when this process was started by an MPI launcher (mpirun,
// mpiexec, srun: read from the environment they set), 0 when it was not.
int launched_ranks();
// Ends every process of the MPI job with `code` (MPI_Abort): after an error on one rank the
// others would wait for it forever in their next collective. Throws without MPI.
[[noreturn]] void mpi_abort(int code);

}  // namespace tp
