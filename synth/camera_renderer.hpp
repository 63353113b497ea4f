#pragma once
// Ray-cast rendering of the left grey camera with its label and depth images (pure).
//
// Each pixel centre casts one ray; the static primitives it can hit are those whose image rectangle
// covers its 8 x 8 pixel tile (binned once per frame, nearest first), so primary rays need no BVH
// traversal. The first hit gives the label (Cityscapes id), the depth
// (camera z, the KITTI depth-benchmark convention) and the radiance: albedo from the filtered
// surface texture x (sky light + sun x cos x shadow), aerial fog towards the far range. Beyond
// max_range_m the pixel counts as sky (label 23, depth 0). The image then goes through the optics
// (3x3 binomial blur, vignetting), the frame's exposure and the sensor (read + shot noise, 8 bit).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/options.hpp"
#include "common/sensors.hpp"
#include "synth/world.hpp"

namespace galimo::synth {

struct PinholeCamera {
  CameraIntrinsics k{718.856, 718.856, 607.1928, 185.2157};  // [px], KITTI sequences 00-02
  int width = 1241;   // [px]
  int height = 376;
};

struct CameraOptions {
  double max_range_m = 250.0;    // farther hits are sky (depth PNG holds < 256 m), (fog_start, 255]
  double fog_start_m = 140.0;    // aerial perspective starts here [m], > 0
  double vignetting = 0.22;      // relative fall-off at the image corners, [0, 0.8]
  double read_noise_dn = 1.0;    // sensor noise sigma at black [grey levels], [0, 10]
  double shot_noise = 0.015;     // variance per grey level (photon noise), [0, 0.2]
  double blur = 0.5;             // weight of the 3x3 binomial blur (0 = sharp), [0, 1]
  bool shadows = true;           // cast shadow rays to the sun

  static constexpr auto Fields() {
    using O = CameraOptions;
    using options::Field;
    return std::tuple{
        Field{"max_range_m", &O::max_range_m, options::LeftOpen(0, 255)},
        Field{"fog_start_m", &O::fog_start_m, options::Above(0)},
        Field{"vignetting", &O::vignetting, options::Closed(0, 0.8)},
        Field{"read_noise_dn", &O::read_noise_dn, options::Closed(0, 10)},
        Field{"shot_noise", &O::shot_noise, options::Closed(0, 0.2)},
        Field{"blur", &O::blur, options::Closed(0, 1)},
        Field{"shadows", &O::shadows},
    };
  }
  void CheckRelations(options::Check& check) const {
    check.Require(max_range_m > fog_start_m, "max_range_m", "must be > fog_start_m");
  }
  bool IsValid(std::string* why) const { return options::Validate(*this, why); }
};

struct CameraFrame {
  int width = 0;
  int height = 0;
  std::vector<std::uint8_t> image;   // grey, row-major
  std::vector<std::uint8_t> labels;  // Cityscapes ids
  std::vector<std::uint16_t> depth;  // camera z x 256, 0 = none
};

class CameraRenderer {
 public:
  CameraRenderer(const World& world, const PinholeCamera& camera, const CameraOptions& options);

  // exposure: the frame's gain (1 = nominal); noise_seed: the frame's sensor-noise stream;
  // threads >= 1 render rows in parallel (the frame does not depend on it).
  CameraFrame Render(const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                     double exposure, std::uint64_t noise_seed, int threads) const;

  // Unit ray of pixel (u, v) in the camera frame (x right, y down, z forward).
  Eigen::Vector3d PixelRay(double u, double v) const;

 private:
  double PixelRadiance(const RayHit& hit, const Ray& ray, const SceneSnapshot& snapshot,
                       RayHints* hints) const;
  double SkyRadiance(const Eigen::Vector3d& dir_world) const;
  struct ImageTiles;
  ImageTiles BinStatics(const Eigen::Isometry3d& T_world_cam) const;
  void RenderRow(int row, const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                 const ImageTiles& tiles, std::vector<float>* radiance, CameraFrame* frame) const;
  void FinishRow(int row, const std::vector<float>& radiance, double exposure,
                 std::uint64_t noise_seed, CameraFrame* frame) const;

  double Response(double linear) const;

  static constexpr int kResponseSize = 1024;
  std::vector<double> response_;
  const World* world_;
  PinholeCamera camera_;
  CameraOptions options_;
};

}  // namespace galimo::synth
