#pragma once
// The layout of a world around a given drive (pure): the route (road 0) as a G1 chain of biarcs
// (straight and arc segments) fitted to the driven ground track, the kind of scene of each
// stretch, the stretches that revisit a street laid out before, and the height of the ground
// (docs/design.md, "Routes from real poses").
//
// Frames: world W as in scene.hpp (x, y horizontal, z up); the poses given are T_world_velo of the
// Velodyne (x forward, y left, z up), mounted velo_height_m above the road. The ego drives in its
// lane: the road centre lies lane_offset_m (of the stretch's scenario, negative = ego right of the
// centre) to the ego's left, blended over blend_m where the kind changes. The ground's height comes
// from the first pass along each street: revisits do not set it.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/options.hpp"
#include "synth/height_field.hpp"
#include "synth/road_network.hpp"
#include "synth/world.hpp"

namespace galimo::synth {

struct RouteLayoutOptions {
  double velo_height_m = 1.73;       // LIDAR above the road [m], > 0
  double step_m = 1.0;               // resampling of the ground track [m], > 0
  double fit_tolerance_m = 0.05;     // max distance of the centre line from its segments [m], > 0
  double max_segment_m = 150.0;      // longest span of one biarc [m], >= 2
  double lead_in_m = 120.0;          // straight road before the first frame (LIDAR looks back) [m], >= 0
  double lead_out_m = 250.0;         // straight road after the last frame (camera looks ahead) [m], >= 0
  double revisit_radius_m = 10.0;    // centre lines closer than this [m], > 0 ...
  double revisit_gap_m = 80.0;       // ... and farther apart along the route [m], > 0, are one street
  double min_stretch_m = 150.0;      // shorter runs of one scene kind join their neighbour [m], >= 0
  double blend_m = 30.0;             // lane offset blend at a change of kind (each side) [m], >= 0
  double window_s = 5.0;             // speed and curvature are averaged over +- this [s], > 0
  double highway_speed_mps = 17.0;   // faster [m/s] and straighter than this [1/m]: highway
  double highway_curvature_per_m = 1.0 / 150.0;
  double urban_speed_mps = 11.0;     // faster (not highway): urban; slower: suburban [m/s], > 0
  HeightFieldOptions ground;

  static constexpr auto Fields() {
    using O = RouteLayoutOptions;
    using options::Field;
    return std::tuple{
        Field{"velo_height_m", &O::velo_height_m, options::Above(0)},
        Field{"step_m", &O::step_m, options::Above(0)},
        Field{"fit_tolerance_m", &O::fit_tolerance_m, options::Above(0)},
        Field{"max_segment_m", &O::max_segment_m, options::AtLeast(2)},
        Field{"lead_in_m", &O::lead_in_m, options::AtLeast(0)},
        Field{"lead_out_m", &O::lead_out_m, options::AtLeast(0)},
        Field{"revisit_radius_m", &O::revisit_radius_m, options::Above(0)},
        Field{"revisit_gap_m", &O::revisit_gap_m, options::Above(0)},
        Field{"min_stretch_m", &O::min_stretch_m, options::AtLeast(0)},
        Field{"blend_m", &O::blend_m, options::AtLeast(0)},
        Field{"window_s", &O::window_s, options::Above(0)},
        Field{"highway_speed_mps", &O::highway_speed_mps, options::Above(0)},
        Field{"highway_curvature_per_m", &O::highway_curvature_per_m, options::Above(0)},
        Field{"urban_speed_mps", &O::urban_speed_mps, options::Above(0)},
        Field{"ground", &O::ground},
    };
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct RouteLayout {
  std::vector<RoadSegment> segments;   // road 0, chained from s = 0
  std::vector<Scenario> kind;          // per segment
  std::vector<bool> revisit;           // per segment: an earlier stretch laid out this street
  std::vector<double> frame_s_m;       // route arc length at each frame
  std::vector<int> frame_segment;      // segment under each frame
  std::vector<double> frame_lane_m;    // intended lateral offset of each frame, left positive
  std::vector<Eigen::Vector3d> frame_ground;  // ground point under the Velodyne of each frame
  // How far each frame's ground point lies above the world's ground [m]: the sensors ride this much
  // lower than the pose given. Millimetres, but where a street is passed again and the given poses
  // put it at another height than the first pass (KITTI 00's ground truth: up to about 2 m).
  std::vector<double> frame_lift_m;
  HeightField ground;
};

// Precondition: T_world_velo.size() == times_s.size() >= 2, times non-decreasing, options.IsValid().
RouteLayout LayOutRoute(const std::vector<Eigen::Isometry3d>& T_world_velo,
                        const std::vector<double>& times_s, const RouteLayoutOptions& options);

}  // namespace galimo::synth
