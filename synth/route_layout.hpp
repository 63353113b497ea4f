#pragma once
// The layout of a world around a given drive (pure): the route (road 0) as a chain of straight and
// arc segments fitted to the driven ground track, the kind of scene of each stretch, the stretches
// that revisit a street laid out before, and the height of the ground (docs/design.md, "Routes from
// real poses").
//
// Frames: world W as in scene.hpp (x, y horizontal, z up); the poses given are T_world_velo of the
// Velodyne (x forward, y left, z up), mounted velo_height_m above the road. The ego drives in its
// lane: the road centre lies lane_offset_m (of the stretch's scenario, negative = ego right of the
// centre) to the ego's left, blended over blend_m where the kind changes. The ground's height comes
// from the first pass along each street: revisits do not set it.

#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "synth/height_field.hpp"
#include "synth/road_network.hpp"
#include "synth/world.hpp"

namespace galimo::synth {

struct RouteLayoutOptions {
  double velo_height_m = 1.73;       // LIDAR above the road [m], > 0
  double step_m = 1.0;               // resampling of the ground track [m], > 0
  double fit_tolerance_m = 0.05;     // max distance of the centre line from its segments [m], > 0
  double max_segment_m = 150.0;      // longest fitted segment [m]
  double lead_in_m = 120.0;          // straight road before the first frame (LIDAR looks back) [m]
  double lead_out_m = 250.0;         // straight road after the last frame (camera looks ahead) [m]
  double revisit_radius_m = 10.0;    // centre lines closer than this ...
  double revisit_gap_m = 80.0;       // ... and farther apart along the route are the same street
  double min_stretch_m = 150.0;      // shorter runs of one scene kind join their neighbour [m]
  double blend_m = 30.0;             // lane offset blend at a change of kind (each side) [m]
  double window_s = 5.0;             // speed and curvature are averaged over +- this [s]
  double highway_speed_mps = 17.0;   // faster and straighter than highway_curvature: highway
  double highway_curvature_per_m = 1.0 / 150.0;
  double urban_speed_mps = 11.0;     // faster (not highway): urban; slower: suburban
  HeightFieldOptions ground;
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

// Precondition: T_world_velo.size() == times_s.size() >= 2, times non-decreasing.
RouteLayout LayOutRoute(const std::vector<Eigen::Isometry3d>& T_world_velo,
                        const std::vector<double>& times_s, const RouteLayoutOptions& options);

}  // namespace galimo::synth
