# Backend tests: a simulated scene with known truth (simulated_scene.cpp), the pure backend, and
# (label e2e) the limo evaluator on a generated sequence.

galimo_add_library(galimo_backend_testing
  SOURCES simulated_scene.cpp
  DEPS galimo_common galimo_frontend Eigen3::Eigen opencv_core)

galimo_add_test(backend_test
  SOURCES backend_test.cpp backend_options_test.cpp landmark_selection_test.cpp motion_prior_test.cpp
          pnp_ransac_test.cpp prior_costs_test.cpp schur_least_squares_test.cpp window_costs_test.cpp
          window_solve_test.cpp
  DEPS galimo_backend galimo_backend_testing galimo_common)

galimo_add_test(limo_evaluator_test
  SOURCES limo_evaluator_test.cpp
  DEPS galimo_limo
  LABELS e2e)
