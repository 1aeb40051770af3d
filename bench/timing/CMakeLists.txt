# The learners' timing workloads (synthetic PPO batches, the off-policy update, the BLAS rate a
# learner is held to) and the load meter they share with the PyTorch peers: measuring code, kept
# out of learners/.
add_library(tp_bench_timing STATIC
  ppo_bench.cpp
  off_policy_bench.cpp)
target_link_libraries(tp_bench_timing PUBLIC tp_learners tp_batch tp_core)
target_compile_options(tp_bench_timing PRIVATE -fno-math-errno)
