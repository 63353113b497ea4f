# worker/backend/: the LIMO backend (pure: motion prior, keyframes, landmark selection, window
# bundle adjustment), the `limo` evaluator (glue) and the `galimo evaluate` / `bench backend`
# commands. All Ceres autodiff functors live in optimization.cpp (compile time on 2 cores); the
# analytic window residuals in window_costs.cpp.

galimo_add_library(galimo_backend
  SOURCES backend.cpp backend_options.cpp landmark_selection.cpp motion_prior.cpp optimization.cpp
          window_costs.cpp
  DEPS galimo_params Eigen3::Eigen Ceres::ceres opencv_core opencv_calib3d)

# Glue: the `limo` evaluator (KITTI reader, frontend cache, metrics, timing, logging).
galimo_add_library(galimo_limo_evaluator
  SOURCES limo_evaluator.cpp
  DEPS galimo_backend galimo_frontend galimo_kitti galimo_metrics spdlog::spdlog)

galimo_add_cli_library(galimo_backend_cli
  SOURCES backend_command.cpp backend_bench.cpp
  DEPS galimo_limo_evaluator galimo_cli_common CLI11::CLI11 nlohmann_json::nlohmann_json)
