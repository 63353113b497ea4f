#pragma once
// Every knob of the LIMO frontend (tracking, labels, depth), one struct per stage, defaults from
// the original (limo-original.md 2.2) and limo-decisions.md (Frontend). The frontend does not
// depend on the five GA-tuned parameters, so one run per sequence serves every evaluation.

#include <string>

#include "worker/frontend/feature_tracker.hpp"
#include "worker/frontend/lidar_depth.hpp"
#include "worker/frontend/semantic_labels.hpp"

namespace galimo {

struct FrontendOptions {
  TrackerOptions tracker;  // feature detection and tracking on image_0
  LabelOptions labels;     // label dilation and vote (used when labels_0/ exists)
  DepthOptions depth;      // LIDAR depth per observation

  // Names the first bad field, e.g. "depth.max_depth_m must be > min_depth_m".
  bool IsValid(std::string* why) const;
};

}  // namespace galimo
