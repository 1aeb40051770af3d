# bench/: measuring tools built as plain executables (arm_fidelity is built with the arm tests),
# and the learners' timing workloads that `taskphase bench ppo|off_policy` and ppo_mpi_bench run.
add_subdirectory(timing)
# Throughput and per-episode statistics of the tank domain under the batch thread pool.
add_executable(tank_step_bench tank_step_bench.cpp)
target_link_libraries(tank_step_bench PRIVATE tp_tank tp_batch)
# Data-parallel PPO: the gradient allreduce and the update time per minibatch under mpirun
# (docs/scaling.md); only with MPI.
if(TP_MPI)
  add_executable(ppo_mpi_bench ppo_mpi_bench.cpp)
  target_link_libraries(ppo_mpi_bench PRIVATE tp_bench_timing tp_learners tp_batch)
endif()
# The tank under perturbed play (the demonstrator with random injection against red's AI),
# against the authors' released game (docs/tank.md).
add_executable(tank_fidelity tank_fidelity.cpp)
target_link_libraries(tank_fidelity PRIVATE tp_tank tp_batch)

# bf16 against fp32 products (oneDNN, libdnnl-dev) beside the learners' sgemm: the measurements
# behind the bf16 path's targets (docs/benchmarks.md). Built when oneDNN is found.
find_package(dnnl CONFIG QUIET)
find_package(OpenMP QUIET)
if(dnnl_FOUND AND OpenMP_CXX_FOUND)
  add_executable(bf16_gemm bf16_gemm.cpp)
  target_link_libraries(bf16_gemm PRIVATE DNNL::dnnl OpenMP::OpenMP_CXX tp_learners)
endif()
