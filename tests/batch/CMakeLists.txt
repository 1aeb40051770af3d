# Tests of the domain-independent batched core.
add_executable(batch_tests test_batch_core.cpp)
target_link_libraries(batch_tests PRIVATE tp_batch GTest::gtest_main)
gtest_discover_tests(batch_tests PROPERTIES LABELS fast)
