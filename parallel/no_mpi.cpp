// Stand-in for the MPI communicator in builds without MPI: says so when asked for it.
#include <stdexcept>
#include <string>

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

namespace tp {

void mpi_abort(int code) {
  throw std::logic_error("mpi_abort(" + std::to_string(code) +
                         ") in a build without MPI: there are no other ranks to stop");
}

}  // namespace tp
