#pragma once
// Sensor value types every stage shares: the pinhole model of camera 0 and a Velodyne scan.
// Plain values; reading and writing them in the KITTI layout is common/kitti's job.

#include <vector>

#include <Eigen/Core>

namespace galimo {

// Pinhole intrinsics of a rectified camera (no distortion), pixel centres at integers.
struct CameraIntrinsics {
  double fx = 0.0;  // focal length [px]
  double fy = 0.0;
  double cx = 0.0;  // principal point [px]
  double cy = 0.0;

  // The image ray through pixel (u, v) at camera depth 1 (not unit length).
  Eigen::Vector3d Ray(double u, double v) const { return {(u - cx) / fx, (v - cy) / fy, 1.0}; }
  // The camera-frame point at camera depth z [m] seen at pixel (u, v): Ray(u, v) * z.
  Eigen::Vector3d BackProject(double u, double v, double z) const { return Ray(u, v) * z; }
  // The pixel of a camera-frame point (precondition: p.z() != 0).
  Eigen::Vector2d Project(const Eigen::Vector3d& p) const {
    return {fx * p.x() / p.z() + cx, fy * p.y() / p.z() + cy};
  }
};

struct LidarPoint {
  float x, y, z;      // Velodyne frame [m]
  float reflectance;  // [0, 1]
};
using LidarScan = std::vector<LidarPoint>;

}  // namespace galimo
