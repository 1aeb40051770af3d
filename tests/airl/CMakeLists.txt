# AIRL: discriminator, dense reward, mixing and checkpoints on the 1-D expert task.
tp_add_gtest(airl_tests test_airl.cpp LIBS tp_learners tp_engine LABELS fast)
# The same through the Lua bindings on a real VM (the tank domain, the PPO agent's hook).
tp_add_gtest(airl_lua_tests test_airl_lua.cpp LIBS tp_shell LABELS fast)
# PPO learning from the AIRL reward alone: a few seconds in Release, so `slow`.
tp_add_gtest(airl_learning_tests test_airl_learning.cpp LIBS tp_learners tp_batch LABELS slow)
# The stabiliser options, the f form, R_d normalisation, the ranking AUC and the state versions.
tp_add_gtest(airl_stabiliser_tests test_airl_stabilisers.cpp LIBS tp_learners tp_batch LABELS fast)
# Reward phasing on pick-and-place: the dense reward's ranking after its first updates (slow).
tp_add_gtest(airl_rp_auc_tests test_airl_rp_auc.cpp LIBS tp_learners tp_engine LABELS slow)
