# common/: what every process shares (docs/design.md, "Layers").
#   galimo_common      status, random numbers, hashing, options checks, trajectory and sensor types
#   galimo_params      the five LIMO parameters and the chromosome codec (pure)
#   galimo_metrics     KITTI devkit metric and APE (pure)
#   galimo_evaluation  what one evaluation asks and returns, and the Evaluator interface
#   galimo_kitti       KITTI dataset reader and writers, fingerprints (glue)
#   galimo_realism     image and LIDAR statistics of a dataset, real against generated (pure)

galimo_add_library(galimo_common SOURCES options.cpp DEPS Eigen3::Eigen)
add_subdirectory(params)
add_subdirectory(metrics)
add_subdirectory(evaluation)
add_subdirectory(kitti)
add_subdirectory(realism)
