#pragma once
// Every knob of the LIMO frontend (tracking, labels, depth), one struct per stage, defaults from
// the original's KITTI configuration with our changes (docs/design.md, "Tracking", "Labels",
// "Depth"). The frontend does not depend on the five GA-tuned parameters, so one run per sequence
// serves every evaluation.

#include <string>

#include "worker/frontend/feature_tracker.hpp"
#include "worker/frontend/lidar_depth.hpp"
#include "worker/frontend/semantic_labels.hpp"

namespace galimo {

struct FrontendOptions {
  TrackerOptions tracker;  // feature detection and tracking on image_0
  LabelOptions labels;     // label dilation and vote (used when labels_0/ exists)
  DepthOptions depth;      // LIDAR depth per observation

  static constexpr auto Fields() {
    using O = FrontendOptions;
    using options::Field;
    return std::tuple{Field{"tracker", &O::tracker}, Field{"labels", &O::labels},
                      Field{"depth", &O::depth}};
  }
  // Names the first bad field, e.g. "depth.max_depth_m: must be > min_depth_m".
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

// Identity of the options and of the frontend algorithm (a version string bumped when the
// algorithm changes its output): 16 hex digits of every field's exact value.
std::string FrontendOptionsFingerprint(const FrontendOptions& options);

}  // namespace galimo
