# coordinator/: the GA (pure), the coordinator service (glue: ZeroMQ, SQLite) and cli/main.cpp of
# the `galimo` executable (the target itself is defined in the top-level CMakeLists.txt).

galimo_add_library(galimo_ga SOURCES ga/ga_engine.cpp ga/ga_operators.cpp ga/ga_state.cpp DEPS galimo_params)

add_subdirectory(service)
