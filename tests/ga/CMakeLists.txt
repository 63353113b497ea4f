galimo_add_test(ga_engine_test
  SOURCES ga_engine_test.cpp ga_operators_test.cpp ga_state_test.cpp
  DEPS galimo_ga)
