# learners/: Eigen networks, Adam, PPO with the demonstrator term and RND, behaviour cloning,
# AIRL and the training Agent; the off-policy core (replay, hindsight relabelling, DDPG/TD3), its
# agent and SAIL on it. Drives domains only through batch/ (VecEnv), never the engine.
add_library(tp_learners STATIC
  memory.cpp
  gemm.cpp
  gemm_bf16.cpp
  normalizer.cpp
  gae.cpp
  actor_critic.cpp
  ppo.cpp
  bc.cpp
  iteration_episodes.cpp
  agent.cpp
  airl.cpp
  airl_state.cpp
  rnd.cpp
  expert_buffer.cpp
  demonstrations.cpp
  replay_buffer.cpp
  hindsight.cpp
  ddpg.cpp
  off_policy_agent.cpp
  teacher_buffer.cpp
  sail_discriminator.cpp
  sail.cpp)
target_link_libraries(tp_learners PUBLIC Eigen3::Eigen tp_batch tp_core tp_parallel Threads::Threads
                      ${CMAKE_DL_LIBS})
# sqrt/exp without errno let the element-wise passes (Adam above all) vectorise; this changes no
# result (unlike -ffast-math, which stays off).
target_compile_options(tp_learners PRIVATE -fno-math-errno)
# precision=bf16 (learners/gemm_bf16.cpp): oneDNN's matmul (libdnnl-dev, built with OpenMP);
# without it the option refuses with the reason.
find_package(dnnl CONFIG QUIET)
find_package(OpenMP QUIET)
if(dnnl_FOUND AND OpenMP_CXX_FOUND)
  target_link_libraries(tp_learners PRIVATE DNNL::dnnl OpenMP::OpenMP_CXX)
  target_compile_definitions(tp_learners PRIVATE TP_HAVE_DNNL)
else()
  message(STATUS "oneDNN not found: precision=bf16 is not built (apt-get install libdnnl-dev)")
endif()
