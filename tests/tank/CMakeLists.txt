# Tests of the tank capture-the-flag domain (rules, observation, controllers, determinism, render).
# fontconfig: the render test releases its font cache at exit (for leak checking).
pkg_check_modules(TANK_FONTCONFIG REQUIRED IMPORTED_TARGET fontconfig)
tp_add_gtest(tank_tests
  test_tank_rules.cpp
  test_tank_observation.cpp
  test_tank_controllers.cpp
  test_tank_determinism.cpp
  test_tank_config.cpp
  test_tank_render.cpp
  test_tank_goal.cpp
  LIBS tp_engine PkgConfig::TANK_FONTCONFIG LABELS fast)
# Perturbed play against the reference's per-game statistics (32 games of 20480 steps per case).
tp_add_gtest(tank_fidelity_tests test_tank_fidelity.cpp LIBS tp_tank tp_batch LABELS slow TIMEOUT 600)
