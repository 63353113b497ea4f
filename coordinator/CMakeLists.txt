# coordinator/: the GA (pure), the coordinator service (glue: ZeroMQ, SQLite) and the `galimo`
# executable, which registers every subcommand.

galimo_add_library(galimo_ga SOURCES ga/ga_engine.cpp DEPS galimo_params)

add_executable(galimo cli/main.cpp)
target_link_libraries(galimo PRIVATE galimo_cli_common CLI11::CLI11)
galimo_target_defaults(galimo)
