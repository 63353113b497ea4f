#pragma once
// The backend's state between frames (pure, internal): keyframes with their poses and ground
// planes, and persistent landmarks. Poses are kept in Ceres's parameter order (q w, x, y, z; then
// t); the window solve copies them into its own buffer.

#include <algorithm>
#include <array>
#include <cstdint>
#include <map>
#include <vector>

#include <Eigen/Geometry>

#include "worker/frontend/tracks.hpp"

namespace galimo::backend {

// Cityscapes label sets (docs/design.md, "Labels").
inline bool IsOutlierLabel(std::uint8_t label) {
  // unlabeled, ego vehicle, rectification border, out of roi, dynamic, sky (23, our choice per
  // docs/design.md, "Labels"), person .. license plate. kNoLabel (255) is an ordinary landmark.
  return label <= 3 || label == 5 || (label >= 23 && label <= 33);
}
inline bool IsShrubberyLabel(std::uint8_t label) { return label == 21 || label == 22; }
inline bool IsGroundLabel(std::uint8_t label) { return label >= 6 && label <= 10; }

struct Keyframe {
  int frame = 0;
  double time_s = 0.0;
  std::array<double, 4> q_cam_world{1, 0, 0, 0};  // Ceres order (w, x, y, z)
  std::array<double, 3> t_cam_world{0, 0, 0};
  // Local ground plane in this KF's camera frame: n . p_cam + d = 0 on the road, n up (-y).
  std::array<double, 3> plane_normal{0, -1, 0};
  double plane_distance = 0.0;
  std::vector<TrackObservation> observations;  // the frame's tracks, sorted by track_id
  bool active = true;

  Eigen::Isometry3d T_cam_world() const {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() =
        Eigen::Quaterniond(q_cam_world[0], q_cam_world[1], q_cam_world[2], q_cam_world[3])
            .normalized()
            .toRotationMatrix();
    T.translation() = Eigen::Vector3d(t_cam_world[0], t_cam_world[1], t_cam_world[2]);
    return T;
  }
  void SetPose(const Eigen::Isometry3d& T_cam_world_in) {
    const Eigen::Quaterniond q(T_cam_world_in.linear());
    q_cam_world = {q.w(), q.x(), q.y(), q.z()};
    const Eigen::Vector3d t = T_cam_world_in.translation();
    t_cam_world = {t.x(), t.y(), t.z()};
  }
  Eigen::Vector3d position_world() const { return T_cam_world().inverse().translation(); }
  const TrackObservation* Find(std::uint64_t track_id) const {
    auto it = std::lower_bound(
        observations.begin(), observations.end(), track_id,
        [](const TrackObservation& o, std::uint64_t id) { return o.track_id < id; });
    return (it != observations.end() && it->track_id == track_id) ? &*it : nullptr;
  }
};

struct Landmark {
  std::uint64_t id = 0;                  // = track id
  std::array<double, 3> p_world{0, 0, 0};
  std::vector<int> keyframes;            // indices into the keyframe list, ascending (= by time)
  bool outlier = false;                  // sticky (original updateLabels)
  bool shrubbery = false;                // sticky (original: never reset to weight 1)
  bool ground = false;                   // recomputed from the newest label before every solve

  Eigen::Vector3d position() const { return {p_world[0], p_world[1], p_world[2]}; }
};

// Landmarks by id: ordered, so every iteration is deterministic. The window solve works on a copy
// in its own buffer (optimization.cpp, WindowParameters), never on the map's nodes.
using LandmarkMap = std::map<std::uint64_t, Landmark>;

}  // namespace galimo::backend
