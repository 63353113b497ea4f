#include "worker/backend/backend_options.hpp"

namespace galimo {

void KeyframeOptions::CheckRelations(options::Check& check) const {
  check.Require(min_window_size <= max_window_size, "min_window_size", "must be <= max_window_size");
}

void LandmarkOptions::CheckRelations(options::Check& check) const {
  check.Require(far_min_m >= near_max_m, "far_min_m", "must be >= near_max_m")
      .Require(min_height_m < max_height_m, "min_height_m", "must be < max_height_m");
}

}  // namespace galimo
