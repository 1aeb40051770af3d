# tests/arm/: the pick-and-place, slide and reach domains (fast), plus the arm measuring tools of bench/.
tp_add_gtest(test_arm_domain test_arm_domain.cpp test_arm_world_layout.cpp test_arm_reach.cpp
             LIBS tp_engine tp_batch LABELS fast)
# Own binary: it replaces the global operator new to count allocations.
tp_add_gtest(test_arm_allocation test_arm_allocation.cpp LIBS tp_arm LABELS fast)

# Measuring tools (plain executables, not tests): fidelity numbers and env-step throughput.
add_executable(arm_fidelity ${TP_SOURCE_DIR}/bench/arm_fidelity.cpp)
target_link_libraries(arm_fidelity PRIVATE tp_arm tp_batch Threads::Threads)
