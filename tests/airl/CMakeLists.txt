# AIRL: discriminator, dense reward, mixing and checkpoints on the 1-D expert task.
tp_add_gtest(airl_tests test_airl.cpp LIBS tp_learners tp_batch LABELS fast)
