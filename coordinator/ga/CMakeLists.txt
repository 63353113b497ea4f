galimo_add_library(galimo_ga
  SOURCES ga_engine.cpp ga_operators.cpp ga_state.cpp
  DEPS galimo_common galimo_params)
