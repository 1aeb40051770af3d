# tests/pendulum/: the Pendulum-v1 reference domain (fidelity, determinism, bad input, the
# swing-up script) and its use from Lua.
tp_add_gtest(test_pendulum test_pendulum_domain.cpp LIBS tp_engine tp_batch LABELS fast)
tp_add_gtest(test_pendulum_lua test_pendulum_lua.cpp LIBS tp_shell LABELS fast)
