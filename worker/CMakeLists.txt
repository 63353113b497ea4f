# worker/: the LIMO pipeline (frontend, backend), the evaluators and the worker service.

add_subdirectory(frontend)
add_subdirectory(backend)
add_subdirectory(service)
