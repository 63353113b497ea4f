galimo_add_library(galimo_params SOURCES limo_params.cpp DEPS galimo_common)
