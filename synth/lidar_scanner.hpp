#pragma once
// Velodyne HDL-64E model (pure): 64 rings, a 360 deg sweep in 0.1 s, ranges up to 120 m.
//
// Ring elevations: upper block of 32 rings from +2 deg down in 1/3 deg steps, lower block of 32
// from -8.85 deg down to -24.9 deg (about 1/2 deg apart). The head spins clockwise seen from above
// and the sweep starts and ends behind the car, so the forward beam fires at the frame time (as
// KITTI triggers the camera). With skew on, each firing uses the pose at its own time and stores
// the point in the sensor frame of that instant: the scan is not motion-compensated, as in KITTI.

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "common/options.hpp"
#include "synth/trajectory.hpp"
#include "synth/world.hpp"

namespace galimo::synth {

std::array<double, 64> HdlRingElevationsDeg();

struct LidarOptions {
  int azimuth_steps = 2083;       // firings per ring and sweep (0.1728 deg), [360, 8192]
  double max_range_m = 120.0;     // (min_range_m, 200]
  double min_range_m = 0.9;       // > 0
  double range_sigma_m = 0.02;    // Gaussian range noise [m], [0, 0.5]
  double period_s = 0.1;          // sweep time [s], > 0
  double dropout = 0.06;          // base probability of a lost return, [0, 0.5] (KITTI ~120k points)
  bool skew = true;               // false: every firing at the frame time
  int snapshots = 16;             // moving-object poses per sweep when skewed, [1, 256]

  static constexpr auto Fields() {
    using O = LidarOptions;
    using options::Field;
    return std::tuple{
        Field{"azimuth_steps", &O::azimuth_steps, options::Closed(360, 8192)},
        Field{"max_range_m", &O::max_range_m, options::LeftOpen(0, 200)},
        Field{"min_range_m", &O::min_range_m, options::Above(0)},
        Field{"range_sigma_m", &O::range_sigma_m, options::Closed(0, 0.5)},
        Field{"period_s", &O::period_s, options::Above(0)},
        Field{"dropout", &O::dropout, options::Closed(0, 0.5)},
        Field{"skew", &O::skew},
        Field{"snapshots", &O::snapshots, options::Closed(1, 256)},
    };
  }
  void CheckRelations(options::Check& check) const {
    check.Require(max_range_m > min_range_m, "max_range_m", "must be > min_range_m");
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct LidarSweep {
  std::vector<Eigen::Vector4f> points;     // x, y, z [m] (sensor frame), reflectance [0, 1]
  std::vector<std::uint8_t> labels;        // Cityscapes id of the surface each point lies on
  std::vector<std::uint8_t> rings;         // 0 = top ring
};

class LidarScanner {
 public:
  LidarScanner(const World& world, const LidarOptions& options);

  // The sweep centred on frame time t_s; noise_seed: the frame's noise stream. threads >= 1 scan
  // rings in parallel; the sweep does not depend on it.
  LidarSweep Scan(const EgoMotion& motion, double t_s, std::uint64_t noise_seed, int threads) const;

 private:
  void ScanRing(int ring, const std::vector<Eigen::Isometry3d>& poses,
                const std::vector<SceneSnapshot>& snapshots, std::uint64_t noise_seed,
                LidarSweep* out) const;

  const World* world_;
  LidarOptions options_;
  std::array<double, 64> elevations_rad_;
  std::vector<Eigen::Vector2d> azimuth_cos_sin_;
};

}  // namespace galimo::synth
