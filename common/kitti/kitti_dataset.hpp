#pragma once
// Reading and writing KITTI odometry datasets (glue: files in, plain values out).
//
// Layout of a dataset root:
//   sequences/NN/calib.txt       P0..P3 (3x4, row-major) and Tr (T_cam0_velo, 3x4)
//   sequences/NN/times.txt       one timestamp [s] per frame
//   sequences/NN/image_0/%06d.png  8-bit grey left camera
//   sequences/NN/velodyne/%06d.bin float32 x, y, z, reflectance (Velodyne frame)
//   sequences/NN/labels_0/%06d.png optional 8-bit Cityscapes label ids per pixel of image_0
//   sequences/NN/depth_0/%06d.png  optional ground-truth depth (uint16, metres x 256, 0 = none)
//   poses/NN.txt                  optional ground truth, 12 numbers per line (T_cam0_cami)
// Every error message names the file (and the line or frame) at fault.
// Writers create missing parent directories and write atomically (temporary file + rename), so a
// reader never sees a half-written file.

#include <array>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <opencv2/core/mat.hpp>

#include "common/geometry.hpp"
#include "common/sensors.hpp"
#include "common/status.hpp"

namespace galimo {

struct KittiCalibration {
  std::array<Eigen::Matrix<double, 3, 4>, 4> P;  // projection matrices of cameras 0..3
  Eigen::Isometry3d T_cam0_velo = Eigen::Isometry3d::Identity();  // "Tr": Velodyne -> camera 0

  CameraIntrinsics intrinsics() const {  // of camera 0
    return {P[0](0, 0), P[0](1, 1), P[0](0, 2), P[0](1, 2)};
  }
};

// calib.txt: lines "P0: 12 numbers" .. "P3:", "Tr: 12 numbers"; an optional "R0_rect: 9 numbers"
// line is accepted and ignored. Any other key, a missing key or a wrong count is an error.
StatusOr<KittiCalibration> ReadCalibration(const std::filesystem::path& file);
Status WriteCalibration(const std::filesystem::path& file, const KittiCalibration& calibration);

// times.txt: one finite, non-decreasing number [s] per line.
StatusOr<std::vector<double>> ReadTimes(const std::filesystem::path& file);
Status WriteTimes(const std::filesystem::path& file, const std::vector<double>& times_s);

// Poses: one line per frame, 12 numbers (row-major 3x4 [R|t]). Written with full precision
// (max_digits10), so a write/read round trip is exact. Reading accepts a missing final newline and
// trailing blank lines; any other line without exactly 12 finite numbers is an error (never skipped).
StatusOr<Trajectory> ReadPoses(const std::filesystem::path& file);
Status WritePoses(const std::filesystem::path& file, const Trajectory& poses);

// A .bin scan: size a multiple of 16 bytes, every number finite (little-endian float32 host).
StatusOr<LidarScan> ReadScan(const std::filesystem::path& file);
Status WriteScan(const std::filesystem::path& file, const LidarScan& scan);

// "%06d" of a frame index: the file stem of image, scan, label and depth files.
std::string FrameFileStem(int frame);

// One sequence of a dataset root, indexed and checked on Open (file counts agree; calib, times and
// poses parse; image_0/*.png and velodyne/*.bin, and labels_0/depth_0 when those folders exist,
// are named %06d consecutively from 0). Images and scans are loaded on demand; Open reads only
// the header of image 0 (its size) and the sizes of the other files.
class KittiSequence {
 public:
  static StatusOr<KittiSequence> Open(const std::filesystem::path& root, const std::string& name);

  const std::string& name() const { return name_; }
  const std::filesystem::path& root() const { return root_; }
  std::filesystem::path directory() const { return root_ / "sequences" / name_; }
  int num_frames() const { return static_cast<int>(times_.size()); }
  const KittiCalibration& calibration() const { return calibration_; }
  const std::vector<double>& times() const { return times_; }
  bool has_labels() const { return has_labels_; }
  bool has_depth() const { return has_depth_; }
  bool has_ground_truth() const { return !ground_truth_.empty(); }
  const Trajectory& ground_truth() const { return ground_truth_; }

  std::filesystem::path image_path(int frame) const;
  std::filesystem::path scan_path(int frame) const;
  std::filesystem::path label_path(int frame) const;
  std::filesystem::path depth_path(int frame) const;
  int image_rows() const { return image_rows_; }  // size of every image (frame 0's) [px]
  int image_cols() const { return image_cols_; }

  // 8-bit grey image; error if it does not decode, is not 8-bit single-channel (no silent
  // conversion) or differs in size from frame 0's image.
  StatusOr<cv::Mat> LoadImage(int frame) const;
  // 8-bit label image of the image's size. Precondition: has_labels().
  StatusOr<cv::Mat> LoadLabels(int frame) const;
  // 16-bit ground-truth depth of image_0 (metres x 256, 0 = none), of the image's size.
  // Precondition: has_depth().
  StatusOr<cv::Mat> LoadDepth(int frame) const;
  StatusOr<LidarScan> LoadScan(int frame) const;

  // Cheap identity of the data: hex digest of the file names and sizes, calib, times and poses.
  // Two machines holding the same sequence compute the same string. 16 hex digits (FNV-1a 64 of
  // the sequence name, every frame file's relative path and size, and the bytes of calib.txt,
  // times.txt and poses/NN.txt). Image and scan contents are not read (that keeps it cheap), so a
  // same-size edit inside one of them is not detected.
  const std::string& fingerprint() const { return fingerprint_; }

 private:
  StatusOr<cv::Mat> LoadPng(const std::filesystem::path& file, int frame, int type,
                            bool present) const;

  std::filesystem::path root_;
  std::string name_;
  KittiCalibration calibration_;
  std::vector<double> times_;
  Trajectory ground_truth_;
  bool has_labels_ = false;
  bool has_depth_ = false;
  std::string fingerprint_;
  int image_rows_ = -1;  // size of frame 0's image (from its PNG header), for the size check
  int image_cols_ = -1;
};

}  // namespace galimo
