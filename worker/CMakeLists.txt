# worker/: the LIMO pipeline and the worker service (docs/design.md, "Layers").
#   frontend/  pure: tracking, labels, LIDAR depth (parameter-independent, cached per sequence)
#   backend/   pure: motion prior, keyframes, landmark selection, window bundle adjustment
#   limo/      glue: the frontend over a KITTI sequence, its cache file, the `limo` evaluator
#   service/   glue: the worker process (ZeroMQ), its datasets, the analytic evaluator

add_subdirectory(frontend)
add_subdirectory(backend)
add_subdirectory(limo)
add_subdirectory(service)
