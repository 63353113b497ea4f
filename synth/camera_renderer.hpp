#pragma once
// Ray-cast rendering of the left grey camera with its label and depth images (pure).
//
// Each pixel centre casts one ray; the static primitives and the vehicles it can hit are those
// whose image rectangle covers its 8 x 8 pixel tile (binned once per frame, statics nearest first),
// so primary rays need no BVH traversal and skip the vehicles out of their tile. The first hit gives the label (Cityscapes id), the depth
// (camera z, the KITTI depth-benchmark convention) and the radiance: albedo from the filtered
// surface texture x (sky light + sun x cos x shadow), aerial fog towards the far range. Beyond
// max_range_m the pixel counts as sky (label 23, depth 0). The radiance image then goes through
// the camera's optics and sensor (camera_sensor.hpp: auto-exposure, PSF, vignetting, noise, 8 bit).

#include <cstdint>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "common/options.hpp"
#include "common/sensors.hpp"
#include "synth/camera_sensor.hpp"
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
  bool shadows = true;           // cast shadow rays to the sun
  CameraSensorOptions sensor;    // optics, auto-exposure and sensor noise

  static constexpr auto Fields() {
    using O = CameraOptions;
    using options::Field;
    return std::tuple{
        Field{"max_range_m", &O::max_range_m, options::LeftOpen(0, 255)},
        Field{"fog_start_m", &O::fog_start_m, options::Above(0)},
        Field{"shadows", &O::shadows},
        Field{"sensor", &O::sensor},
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

  // exposure_error: the auto-exposure's deviation from the metered exposure (1 = on target);
  // noise_seed: the frame's sensor-noise stream; threads >= 1 render rows in parallel (the frame
  // does not depend on it).
  CameraFrame Render(const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                     double exposure_error, std::uint64_t noise_seed, int threads) const;

  // Unit ray of pixel (u, v) in the camera frame (x right, y down, z forward).
  Eigen::Vector3d PixelRay(double u, double v) const;

 private:
  double PixelRadiance(const RayHit& hit, const Ray& ray, const SceneSnapshot& snapshot,
                       RayHints* hints) const;
  double SkyRadiance(const Eigen::Vector3d& dir_world) const;
  struct ImageTiles;
  ImageTiles BinPrimitives(const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot) const;
  void RenderRow(int row, const Eigen::Isometry3d& T_world_cam, const SceneSnapshot& snapshot,
                 const ImageTiles& tiles, std::vector<float>* radiance, CameraFrame* frame) const;

  const World* world_;
  PinholeCamera camera_;
  CameraOptions options_;
  CameraSensor sensor_;
};

}  // namespace galimo::synth
