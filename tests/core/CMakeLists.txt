# tests/core/: the shared pieces (the checksummed envelope of snapshots and checkpoints).
tp_add_gtest(core_tests test_sealed.cpp LIBS tp_core LABELS fast)
