#pragma once
// Summary statistics of a FrontendSequence (pure), printed by `galimo frontend`.

#include <cstdint>
#include <map>
#include <vector>

#include "worker/frontend/tracks.hpp"

namespace galimo {

struct FrontendStats {
  int frames = 0;
  double tracks_mean = 0;  // observations per frame, over frames 1.. (frame 0 holds only newborns)
  int tracks_min = 0;
  int tracks_max = 0;
  std::int64_t observations = 0;        // over all frames
  double share_depth_object = 0;        // of all observations
  double share_depth_ground = 0;
  std::int64_t tracks = 0;              // distinct track ids
  double length_mean = 0;               // observations per track
  int length_median = 0;
  int length_max = 0;
  std::map<int, std::int64_t> length_histogram;  // lower bucket bound (2,3,6,11,21,51,101) -> tracks
  std::map<int, std::int64_t> label_counts;      // label id -> observations (kNoLabel included)
};

FrontendStats ComputeFrontendStats(const FrontendSequence& sequence);

}  // namespace galimo
