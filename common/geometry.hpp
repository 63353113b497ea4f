#pragma once
// Trajectory conventions shared by every stage.
//
// A KITTI pose i is T_cam0_cami: it maps points from camera i (x right, y down, z forward) into
// the frame of camera 0 at frame 0. A Trajectory holds one pose per frame, frame 0 first.

#include <vector>

#include <Eigen/Geometry>

namespace galimo {

using Trajectory = std::vector<Eigen::Isometry3d>;

}  // namespace galimo
