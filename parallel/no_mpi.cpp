// Stand-in for the MPI communicator in builds without MPI: says so when asked for it.
#include <stdexcept>

#include "parallel/communicator.h"

namespace tp {

bool mpi_built() {
  return false;
}

std::shared_ptr<Communicator> mpi_world() {
  throw std::runtime_error(
      "this taskphase was built without MPI: install libopenmpi-dev and reconfigure with "
      "-DTP_MPI=ON for data-parallel training");
}

}  // namespace tp
