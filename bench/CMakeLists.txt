# bench/: measuring tools built as plain executables (arm_fidelity is built with the arm tests).
# Throughput and per-episode statistics of the tank domain under the batch thread pool.
add_executable(tank_step_bench tank_step_bench.cpp)
target_link_libraries(tank_step_bench PRIVATE tp_tank tp_batch)
