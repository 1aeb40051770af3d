# sweep/: grids of `taskphase run` tasks, each with its own results database, run as local
# processes or as a Slurm job array; the shell's `taskphase sweep` is a thin front end on it.
add_library(tp_sweep STATIC
  grid.cpp        # --over and the tasks it expands to
  sweep_file.cpp  # sweep.json
  task_state.cpp  # each task's state from its database; resume or restart; merge
  local.cpp       # the local back end
  slurm.cpp)      # the Slurm back end
target_link_libraries(tp_sweep PUBLIC tp_store tp_core)
