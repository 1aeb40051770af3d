# Tests of the tank capture-the-flag domain (rules, observation, controllers, determinism, render).
tp_add_gtest(tank_tests
  test_tank_rules.cpp
  test_tank_observation.cpp
  test_tank_controllers.cpp
  test_tank_determinism.cpp
  test_tank_config.cpp
  test_tank_render.cpp
  LIBS tp_engine LABELS fast)
