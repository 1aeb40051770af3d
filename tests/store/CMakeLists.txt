# Tests of the results store: schema, round trips, views, example queries, crash safety, concurrency,
# merging.
tp_add_gtest(test_store test_store.cpp test_store_processes.cpp test_merge.cpp test_run_checkpoint.cpp
             LIBS tp_store LABELS fast)
target_compile_definitions(test_store PRIVATE TP_TASKPHASE_BIN="$<TARGET_FILE:taskphase>")
add_dependencies(test_store taskphase)
