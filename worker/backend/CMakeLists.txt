# All Ceres autodiff functors live in optimization.cpp (compile time on 2 cores); the analytic
# residuals in prior_costs.cpp (motion refinement) and window_costs.cpp (window).
galimo_add_library(galimo_backend
  SOURCES backend.cpp backend_options.cpp landmark_selection.cpp motion_prior.cpp optimization.cpp
          pnp_ransac.cpp prior_costs.cpp schur_least_squares.cpp window_costs.cpp
  DEPS galimo_frontend galimo_common galimo_params Eigen3::Eigen Ceres::ceres opencv_core
       opencv_calib3d)
