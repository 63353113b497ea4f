galimo_add_library(galimo_limo
  SOURCES frontend.cpp track_cache.cpp limo_evaluator.cpp
  DEPS galimo_frontend galimo_backend galimo_common galimo_params galimo_evaluation galimo_kitti
       galimo_metrics spdlog::spdlog)
