# worker/backend/: the LIMO backend (pure: motion prior, keyframes, landmark selection, window
# bundle adjustment), the `limo` evaluator (glue) and the `galimo evaluate` / `bench backend`
# commands. All Ceres autodiff functors live in optimization.cpp (compile time on 2 cores).

galimo_add_library(galimo_backend
  SOURCES backend.cpp backend_options.cpp landmark_selection.cpp motion_prior.cpp optimization.cpp
  DEPS galimo_params Eigen3::Eigen Ceres::ceres opencv_core opencv_calib3d)
