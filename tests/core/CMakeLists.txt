# tests/core/: the shared pieces (the checksummed envelope of snapshots and checkpoints).
tp_add_gtest(core_tests test_field_ranges.cpp test_memory_limit.cpp test_sealed.cpp LIBS tp_core LABELS fast)
