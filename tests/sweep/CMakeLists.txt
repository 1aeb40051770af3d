# Tests of sweeps: the grid, sweep.json, the Slurm script, the local back end under a failing, a
# killed and an interrupted task (a small writer script, a few seconds), and the Slurm back end on
# a single-node Slurm the test starts itself (skipped when the Slurm packages are missing).
tp_add_gtest(test_sweep test_sweep.cpp LIBS tp_sweep LABELS fast)
target_compile_definitions(test_sweep PRIVATE TP_TASKPHASE_BIN="$<TARGET_FILE:taskphase>")
add_dependencies(test_sweep taskphase)

# Not discovered test by test: the executable exits with 77 (ctest: skipped) when munged,
# slurmctld, slurmd, sbatch or squeue is missing, so a machine without Slurm never passes it
# silently.
add_executable(test_sweep_slurm test_sweep_slurm.cpp)
target_link_libraries(test_sweep_slurm PRIVATE tp_store GTest::gtest)
target_compile_definitions(test_sweep_slurm PRIVATE TP_SOURCE_DIR="${CMAKE_SOURCE_DIR}"
                           TP_TASKPHASE_BIN="$<TARGET_FILE:taskphase>")
add_dependencies(test_sweep_slurm taskphase)
add_test(NAME sweep.slurm COMMAND test_sweep_slurm)
set_tests_properties(sweep.slurm PROPERTIES LABELS slow TIMEOUT 900 SKIP_RETURN_CODE 77)
