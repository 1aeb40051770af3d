# tests/learners: gradient checks, hand-computed vectors, PPO properties and tiny learning tasks.
tp_add_gtest(test_learners_vectors test_learners_vectors.cpp LIBS tp_learners LABELS fast)
tp_add_gtest(test_learners_gradcheck test_learners_gradcheck.cpp LIBS tp_learners LABELS fast)
tp_add_gtest(test_demo_term test_demo_term.cpp LIBS tp_learners LABELS fast)
tp_add_gtest(test_learners_ppo test_learners_ppo.cpp LIBS tp_learners tp_batch LABELS fast)
# A few seconds in Release, too long under the sanitizers: `slow`.
tp_add_gtest(test_learners_tank test_learners_tank.cpp LIBS tp_learners tp_engine LABELS slow)
tp_add_gtest(test_learners_lua test_learners_lua.cpp LIBS tp_shell LABELS fast)
tp_add_gtest(test_guide_term test_guide_term.cpp LIBS tp_learners tp_batch LABELS fast)
tp_add_gtest(test_rnd test_rnd.cpp LIBS tp_learners tp_batch LABELS fast)
tp_add_gtest(test_off_policy test_off_policy.cpp LIBS tp_learners tp_batch LABELS fast)
tp_add_gtest(test_sail test_sail.cpp LIBS tp_learners tp_batch LABELS fast)
tp_add_gtest(test_demonstrations test_demonstrations.cpp LIBS tp_learners tp_engine LABELS fast)
tp_add_gtest(test_bf16_products test_bf16_products.cpp LIBS tp_learners LABELS fast)
