# engine/pendulum/: Gymnasium's Pendulum-v1, a reference task for the learners (tp_pendulum).
add_library(tp_pendulum STATIC pendulum_domain.cpp)
target_link_libraries(tp_pendulum PUBLIC tp_core)
