# coordinator/: the GA (pure) and the coordinator service (glue: ZeroMQ, SQLite, job files).

add_subdirectory(ga)
add_subdirectory(service)
