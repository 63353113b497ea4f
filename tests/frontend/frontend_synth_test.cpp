// The frontend against ground truth on a generated sequence (`galimo synth`, urban, 15 frames,
// LIDAR sweep without motion skew so the scan and the image see the same instant): depth against
// depth_0, tracks against the true projection of the tracked static point.

#include <algorithm>
#include <cmath>
#include <map>
#include <set>

#include <gtest/gtest.h>

#include "tests/frontend/test_util.hpp"
#include "worker/limo/frontend.hpp"

namespace galimo {
namespace {

using testing::TempDir;

double Quantile(std::vector<double> values, double q) {
  if (values.empty()) return NAN;
  std::sort(values.begin(), values.end());
  return values[std::min(values.size() - 1, static_cast<std::size_t>(q * values.size()))];
}

class FrontendSynth : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new TempDir("synth");
    const std::string command = std::string(GALIMO_BINARY) + " synth --scenario urban --frames 30 " +
                                "--seed 3 --lidar-skew off --out " + dir_->path().string() +
                                " --sequence 00 > /dev/null 2>&1";
    ASSERT_EQ(std::system(command.c_str()), 0) << command;
    StatusOr<KittiSequence> sequence = KittiSequence::Open(dir_->path(), "00");
    ASSERT_TRUE(sequence.ok()) << sequence.message();
    sequence_ = new KittiSequence(*sequence);
    StatusOr<FrontendSequence> tracks = RunFrontend(*sequence_, FrontendOptions{});
    ASSERT_TRUE(tracks.ok()) << tracks.message();
    tracks_ = new FrontendSequence(std::move(*tracks));
  }
  static void TearDownTestSuite() {
    delete tracks_;
    delete sequence_;
    delete dir_;
  }
  // Ground-truth camera z [m] at the pixel nearest to (u, v); 0 when none.
  static double TrueDepth(const cv::Mat& depth, float u, float v) {
    const int col = static_cast<int>(std::lround(u));
    const int row = static_cast<int>(std::lround(v));
    if (col < 0 || row < 0 || col >= depth.cols || row >= depth.rows) return 0;
    return depth.at<std::uint16_t>(row, col) / 256.0;
  }
  static TempDir* dir_;
  static KittiSequence* sequence_;
  static FrontendSequence* tracks_;
};
TempDir* FrontendSynth::dir_ = nullptr;
KittiSequence* FrontendSynth::sequence_ = nullptr;
FrontendSequence* FrontendSynth::tracks_ = nullptr;

TEST_F(FrontendSynth, LabelsAreVotedFromLabels0) {
  ASSERT_TRUE(sequence_->has_labels());
  EXPECT_TRUE(tracks_->has_labels);
  std::map<int, int> counts;
  for (const FrameTracks& frame : tracks_->frames) {
    for (const TrackObservation& o : frame.observations) {
      ASSERT_LE(o.label, 33);
      ++counts[o.label];
    }
  }
  EXPECT_GE(counts.size(), 3u);
}

TEST_F(FrontendSynth, DepthMatchesGroundTruth) {
  ASSERT_TRUE(sequence_->has_depth());
  std::vector<double> object_errors, ground_errors;
  int gross = 0, with_depth = 0, observations = 0;
  for (int k = 0; k < sequence_->num_frames(); ++k) {
    StatusOr<cv::Mat> depth = sequence_->LoadDepth(k);
    ASSERT_TRUE(depth.ok()) << depth.message();
    for (const TrackObservation& o : tracks_->frames[k].observations) {
      ++observations;
      const double truth = TrueDepth(*depth, o.u, o.v);
      if (o.depth_kind == DepthKind::kNone || truth <= 0) continue;
      ++with_depth;
      const double error = std::abs(o.depth_m - truth);
      gross += error > 1.0;
      (o.depth_kind == DepthKind::kObjectPlane ? object_errors : ground_errors).push_back(error);
    }
  }
  std::printf("observations %d, with depth %d (object %zu, ground %zu)\n", observations, with_depth,
              object_errors.size(), ground_errors.size());
  std::printf("object: median %.4f m, p95 %.4f m; ground: median %.4f m, p95 %.4f m; gross %.2f %%\n",
              Quantile(object_errors, 0.5), Quantile(object_errors, 0.95), Quantile(ground_errors, 0.5),
              Quantile(ground_errors, 0.95), 100.0 * gross / std::max(1, with_depth));
  ASSERT_GT(object_errors.size(), 100u);
  ASSERT_GT(ground_errors.size(), 100u);
  EXPECT_LE(Quantile(object_errors, 0.5), 0.05);
  EXPECT_LE(Quantile(object_errors, 0.95), 0.30);
  EXPECT_LE(Quantile(ground_errors, 0.5), 0.05);
  EXPECT_LE(Quantile(ground_errors, 0.95), 0.30);
  EXPECT_LE(gross, 0.02 * with_depth);
}

// True when the camera z around (col, row) is that of one plane: its inverse is affine in the
// pixel coordinates, so its second differences vanish (up to the 1/256 m quantisation). A corner
// where the window straddles a depth discontinuity is formed by two surfaces at once and slides
// along the silhouette as the view changes: it is no fixed 3D point to measure drift against.
bool OnOnePlane(const cv::Mat& depth, int col, int row, int radius) {
  if (col - radius - 1 < 0 || row - radius - 1 < 0 || col + radius + 1 >= depth.cols ||
      row + radius + 1 >= depth.rows) {
    return false;
  }
  auto inverse = [&depth](int c, int r) {
    const std::uint16_t z = depth.at<std::uint16_t>(r, c);
    return z == 0 ? 0.0 : 256.0 / z;
  };
  const double centre = inverse(col, row);
  if (centre == 0.0) return false;
  for (int r = row - radius; r <= row + radius; ++r) {
    for (int c = col - radius; c <= col + radius; ++c) {
      if (inverse(c, r) == 0.0) return false;
      const double along_u = inverse(c - 1, r) - 2 * inverse(c, r) + inverse(c + 1, r);
      const double along_v = inverse(c, r - 1) - 2 * inverse(c, r) + inverse(c, r + 1);
      if (std::max(std::abs(along_u), std::abs(along_v)) > 0.02 * centre) return false;
    }
  }
  return true;
}

// A track's first observation (the detected corner, an integer pixel, where depth_0 is exact)
// back-projected with the true depth and carried to later frames with the true poses: the tracked
// position must stay on the true projection. Measured only for tracks that start on a static
// surface: not on vehicles (labels 26..33, possibly moving) nor vegetation (21, which sways and
// flutters in the generated world), and not at a depth discontinuity (OnOnePlane over the LK
// window). A track whose first observation is left out is left out for good.
TEST_F(FrontendSynth, TracksFollowTheTrueProjectionOfStaticPoints) {
  ASSERT_TRUE(sequence_->has_ground_truth());
  const Trajectory& T_w_cam = sequence_->ground_truth();
  const CameraIntrinsics k = tracks_->intrinsics;
  const int lk_radius = FrontendOptions{}.tracker.lk_window_px / 2;
  struct Start {
    int frame;
    int label;
    Eigen::Vector3d p_world;
  };
  std::map<std::uint64_t, Start> starts;
  std::set<std::uint64_t> left_out;
  std::map<int, std::vector<double>> drift_by_age;
  std::map<int, std::vector<double>> drift_at_10_by_label;
  int at_discontinuity = 0;
  for (int f = 0; f < sequence_->num_frames(); ++f) {
    StatusOr<cv::Mat> depth = sequence_->LoadDepth(f);
    StatusOr<cv::Mat> labels = sequence_->LoadLabels(f);
    ASSERT_TRUE(depth.ok() && labels.ok());
    for (const TrackObservation& o : tracks_->frames[f].observations) {
      if (left_out.count(o.track_id)) continue;
      auto it = starts.find(o.track_id);
      if (it == starts.end()) {
        const int col = static_cast<int>(std::lround(o.u));
        const int row = static_cast<int>(std::lround(o.v));
        ASSERT_EQ(col, o.u) << "a track starts at the detected corner, an integer pixel";
        ASSERT_EQ(row, o.v);
        const double z = TrueDepth(*depth, o.u, o.v);
        const int label = labels->at<std::uint8_t>(row, col);
        const bool on_plane = z > 0 && OnOnePlane(*depth, col, row, lk_radius);
        at_discontinuity += z > 0 && !on_plane;
        if (!on_plane || label == 21 || (label >= 26 && label <= 33)) {
          left_out.insert(o.track_id);
          continue;
        }
        const Eigen::Vector3d p_cam = k.BackProject(o.u, o.v, z);
        starts[o.track_id] = {f, label, T_w_cam[f] * p_cam};
        continue;
      }
      const Eigen::Vector3d p = T_w_cam[f].inverse() * it->second.p_world;
      const double du = k.fx * p.x() / p.z() + k.cx - o.u;
      const double dv = k.fy * p.y() / p.z() + k.cy - o.v;
      const int age = f - it->second.frame;
      drift_by_age[age].push_back(std::hypot(du, dv));
      if (age == 10) drift_at_10_by_label[it->second.label].push_back(std::hypot(du, dv));
    }
  }
  std::printf("measured tracks %zu, left out %zu (%d at a depth discontinuity)\n", starts.size(),
              left_out.size(), at_discontinuity);
  for (const auto& [age, drifts] : drift_by_age) {
    std::printf("age %2d: %5zu tracks, median drift %.3f px, p90 %.3f px\n", age, drifts.size(),
                Quantile(drifts, 0.5), Quantile(drifts, 0.9));
  }
  for (const auto& [label, drifts] : drift_at_10_by_label) {
    std::printf("age 10, label %2d: %4zu tracks, median drift %.3f px\n", label, drifts.size(),
                Quantile(drifts, 0.5));
  }
  // The figure: median drift under 0.5 px over 10 frames.
  ASSERT_GE(drift_by_age[10].size(), 50u);
  EXPECT_LT(Quantile(drift_by_age[1], 0.5), 0.5);
  EXPECT_LT(Quantile(drift_by_age[5], 0.5), 0.5);
  EXPECT_LT(Quantile(drift_by_age[10], 0.5), 0.5);
}

}  // namespace
}  // namespace galimo
