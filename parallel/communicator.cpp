// The single-process communicator.
#include "parallel/communicator.h"

#include <algorithm>
#include <stdexcept>

namespace tp {

void SingleProcess::allgather(std::span<const double> mine, std::span<double> all) {
  if (all.size() != mine.size())
    throw std::invalid_argument("allgather: the output must hold size() * input elements");
  std::copy(mine.begin(), mine.end(), all.begin());
}

Communicator& single_process() {
  static SingleProcess one;
  return one;
}

}  // namespace tp
