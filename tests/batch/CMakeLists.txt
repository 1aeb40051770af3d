# Tests of the domain-independent batched core.
tp_add_gtest(batch_tests test_batch_core.cpp LIBS tp_batch LABELS fast)
