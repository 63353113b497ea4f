// Landmark selection: semantic outliers, cheirality, forced ground, voxel ties, bin caps, flow.

#include <gtest/gtest.h>

#include "worker/backend/landmark_selection.hpp"

namespace galimo::backend {
namespace {

// Two KFs 1 m apart along z, looking along +z; landmarks observed in both.
struct Window {
  std::vector<Keyframe> keyframes;
  LandmarkMap landmarks;
  std::vector<int> active{0, 1};

  Window() {
    keyframes.resize(2);
    keyframes[1].frame = 1;
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.translation() = Eigen::Vector3d(0, 0, -1);  // T_cam_world of a camera at z = +1
    keyframes[1].SetPose(T);
  }

  void Add(std::uint64_t id, const Eigen::Vector3d& p, std::uint8_t label = kNoLabel,
           float u0 = 100, float u1 = 100) {
    Landmark l;
    l.id = id;
    l.p_world = {p.x(), p.y(), p.z()};
    l.keyframes = {0, 1};
    l.outlier = IsOutlierLabel(label);
    l.ground = IsGroundLabel(label);
    landmarks.emplace(id, l);
    for (int k : {0, 1}) {
      TrackObservation obs;
      obs.track_id = id;
      obs.u = k == 0 ? u0 : u1;
      obs.label = label;
      keyframes[k].observations.push_back(obs);
    }
  }
};

TEST(LandmarkSelectionTest, SemanticOutliersAndPointsBehindACameraAreDropped) {
  Window w;
  w.Add(1, {0, 0, 10});
  w.Add(2, {1, 0, 10}, /*car*/ 26);
  w.Add(3, {2, 0, 10}, /*sky*/ 23);
  w.Add(4, {3, 0, 0.5});  // in front of KF 0, behind KF 1
  w.Add(5, {4, 0, 10}, /*vegetation*/ 21);
  const auto selected = SelectLandmarks(w.keyframes, w.active, w.landmarks, {}, {}, 1);
  EXPECT_EQ(selected, (std::vector<std::uint64_t>{1, 5}));
}

TEST(LandmarkSelectionTest, OneVoxelKeepsTheOldestLandmark) {
  Window w;
  w.Add(7, {0.10, 0.05, 10.1});
  w.Add(3, {0.20, 0.10, 10.2});  // same 0.5 x 0.3 x 0.5 voxel, older id
  w.Add(9, {5.0, 0.0, 10.0});
  for (auto& kf : w.keyframes) {
    std::sort(kf.observations.begin(), kf.observations.end(),
              [](auto& a, auto& b) { return a.track_id < b.track_id; });
  }
  const auto selected = SelectLandmarks(w.keyframes, w.active, w.landmarks, {}, {}, 1);
  EXPECT_EQ(selected, (std::vector<std::uint64_t>{3, 9}));
}

TEST(LandmarkSelectionTest, NearBinKeepsTheLargestFlowAndFarBinTheLongestTracks) {
  Window w;
  for (std::uint64_t id = 1; id <= 6; ++id) {  // near, flow = id px
    w.Add(id, {double(id), 0, 8}, kNoLabel, 100, 100 + float(id));
  }
  for (std::uint64_t id = 10; id <= 12; ++id) w.Add(id, {double(id) * 3, 0, 60});  // far
  w.landmarks.at(10).keyframes = {0};  // a shorter track
  BinLimits limits{2, 400, 2};
  const auto selected = SelectLandmarks(w.keyframes, w.active, w.landmarks, limits, {}, 1);
  EXPECT_EQ(selected, (std::vector<std::uint64_t>{5, 6, 11, 12}));
}

TEST(LandmarkSelectionTest, MiddleDrawIsSeededAndCapped) {
  Window w;
  for (std::uint64_t id = 1; id <= 40; ++id) w.Add(id, {16.0 + 0.5 * id, 0, 10});
  BinLimits limits{400, 5, 400};
  const auto a = SelectLandmarks(w.keyframes, w.active, w.landmarks, limits, {}, 1);
  const auto b = SelectLandmarks(w.keyframes, w.active, w.landmarks, limits, {}, 1);
  const auto c = SelectLandmarks(w.keyframes, w.active, w.landmarks, limits, {}, 2);
  EXPECT_EQ(a.size(), 5u);
  EXPECT_EQ(a, b);
  EXPECT_NE(a, c);
}

TEST(LandmarkSelectionTest, GroundLandmarksAreForcedEvenWhenBinsAreEmpty) {
  Window w;
  for (std::uint64_t id = 1; id <= 60; ++id) w.Add(id, {0.6 * double(id), 1.65, 5}, /*road*/ 7);
  LandmarkOptions options;
  options.forced_ground_per_keyframe = 50;
  const auto selected = SelectLandmarks(w.keyframes, w.active, w.landmarks, {0, 0, 0}, options, 1);
  ASSERT_EQ(selected.size(), 50u);  // both KFs see the same 50 nearest
  EXPECT_EQ(selected.front(), 1u);
  EXPECT_EQ(selected.back(), 50u);
}

TEST(LandmarkSelectionTest, FlowOfALandmarkSeenOnceIsZeroAndPolylineDistanceIsExact) {
  Window w;
  w.Add(1, {0, 0, 10}, kNoLabel, 100, 103);
  EXPECT_FLOAT_EQ(AccumulatedFlow(w.landmarks.at(1), w.keyframes, w.active), 3.0);
  w.landmarks.at(1).keyframes = {1};
  EXPECT_EQ(AccumulatedFlow(w.landmarks.at(1), w.keyframes, w.active), 0.0);
  const std::vector<Eigen::Vector3d> path{{0, 0, 0}, {0, 0, 10}, {10, 0, 10}};
  EXPECT_DOUBLE_EQ(DistanceToPolyline({3, 0, 5}, path), 3.0);
  EXPECT_DOUBLE_EQ(DistanceToPolyline({5, 0, 14}, path), 4.0);
  EXPECT_DOUBLE_EQ(DistanceToPolyline({0, 0, -2}, path), 2.0);
}

}  // namespace
}  // namespace galimo::backend
