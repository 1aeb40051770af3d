// The single-process communicator.
#include "parallel/communicator.h"

#include <algorithm>
#include <cstdlib>
#include <cstring>
#include <stdexcept>
#include <string>

namespace tp {

void SingleProcess::allgather(std::span<const double> mine, std::span<double> all) {
  if (all.size() != mine.size())
    throw std::invalid_argument("allgather: the output must hold size() * input elements");
  std::copy(mine.begin(), mine.end(), all.begin());
}

void broadcast_bytes(Communicator& comm, std::vector<uint8_t>& bytes) {
  if (comm.size() == 1) return;
  uint64_t n = bytes.size();
  comm.broadcast(std::span<uint8_t>(reinterpret_cast<uint8_t*>(&n), sizeof n));
  bytes.resize(n);
  comm.broadcast(std::span<uint8_t>(bytes));
}

int launched_ranks() {
  // Open MPI's mpirun, then the PMI variables of MPICH's Hydra and of Slurm's srun.
  for (const char* var : {"OMPI_COMM_WORLD_SIZE", "PMI_SIZE", "PMIX_SIZE"}) {
    const char* v = std::getenv(var);
    if (v && *v) {
      const long n = std::strtol(v, nullptr, 10);
      if (n >= 1 && n < (1L << 30)) return static_cast<int>(n);
    }
  }
  return 0;
}

Communicator& single_process() {
  static SingleProcess one;
  return one;
}

}  // namespace tp
