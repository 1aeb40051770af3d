# Golden outputs recorded before the layers were rearranged: training runs, evaluations, renders
# and the tank bench's episode table must stay bit-identical (tests/golden/README.md).
foreach(t runs:slow outputs:fast)
  string(REPLACE ":" ";" parts ${t})
  list(GET parts 0 name)
  list(GET parts 1 label)
  tp_add_gtest(test_golden_${name} test_golden_${name}.cpp LABELS ${label} TIMEOUT 300)
  target_compile_definitions(test_golden_${name} PRIVATE
                             TP_TASKPHASE_BIN="$<TARGET_FILE:taskphase>"
                             TP_TANK_STEP_BENCH_BIN="$<TARGET_FILE:tank_step_bench>")
  add_dependencies(test_golden_${name} taskphase tank_step_bench)
endforeach()
