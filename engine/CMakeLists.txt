# engine/: domains and their physics, and the registry that builds them by name. Depends only on
# core/; knows nothing of batching, learners, Lua or the store.
add_subdirectory(tank)
add_subdirectory(arm)
add_subdirectory(pendulum)

add_library(tp_engine STATIC registry.cpp)
target_link_libraries(tp_engine PUBLIC tp_core tp_tank tp_arm tp_pendulum)
