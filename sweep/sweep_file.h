// sweep.json: a sweep's grid and tasks on disk, written atomically and read back with every task.
#pragma once

#include <string>

#include "sweep/grid.h"

namespace tp::sweep {

void write_sweep_json(const Sweep& s);
Sweep read_sweep_json(const std::string& dir);
bool sweep_json_exists(const std::string& dir);

}  // namespace tp::sweep
