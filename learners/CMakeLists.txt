# learners/: Eigen networks, Adam, PPO with the demonstrator term, behaviour cloning.
add_library(tp_learners STATIC
  memory.cpp
  normalizer.cpp
  gae.cpp
  actor_critic.cpp
  ppo.cpp
  bc.cpp
  ppo_bench.cpp)
target_link_libraries(tp_learners PUBLIC Eigen3::Eigen tp_core Threads::Threads)
if(TARGET tp_batch)
  target_link_libraries(tp_learners PUBLIC tp_batch)
endif()
target_sources(tp_learners PRIVATE airl.cpp expert_buffer.cpp)  # AIRL: reward phasing
