// Worlds laid out around real KITTI drives (`galimo synth --route`): the ground truth written is
// the input, the ego lane stays on the fitted road, the ground follows the drive's height, a street
// passed twice has one set of objects, the scene kind follows speed and curvature, and the command
// names the file at fault. Worlds come from the fixture's ground truth; only a few frames render.

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <set>
#include <string>

#include <gtest/gtest.h>

#include "common/kitti/kitti_dataset.hpp"
#include "synth/io/synth_writer.hpp"
#include "synth/occupancy_grid.hpp"
#include "synth/route_layout.hpp"
#include "synth/synth_sequence.hpp"
#include "tests/synth/footprint.hpp"
#include "tests/common/run_command.hpp"

namespace galimo::synth {
namespace {
namespace fs = std::filesystem;

std::string GtFile(const std::string& sequence) {
  return std::string(GALIMO_FIXTURES_DIR) + "/kitti/gt_poses/" + sequence + ".txt";
}

RouteInput Route(const std::string& sequence) {
  StatusOr<Trajectory> poses = ReadPoses(GtFile(sequence));
  EXPECT_TRUE(poses.ok()) << poses.message();
  RouteInput route;
  if (poses.ok()) route.T_cam0_cami = std::move(*poses);
  return route;
}

// One generator per sequence for the whole test binary (building the world of 00 takes seconds).
const SequenceGenerator& Clone(const std::string& sequence, int frames = 0) {
  static std::map<std::pair<std::string, int>, std::unique_ptr<SequenceGenerator>> clones;
  auto& slot = clones[{sequence, frames}];
  if (!slot) {
    SynthOptions options;
    options.frames = frames;
    const auto start = std::chrono::steady_clock::now();
    slot = std::make_unique<SequenceGenerator>(options, Route(sequence));
    std::cout << "[ route    ] " << sequence << " (" << slot->num_frames() << " frames): world built in "
              << std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count() << " s, "
              << slot->world().roads().segments().size() << " road segments, " << slot->world().num_static()
              << " static primitives\n";
  }
  return *slot;
}

double Median(std::vector<double> v) {
  std::nth_element(v.begin(), v.begin() + v.size() / 2, v.end());
  return v[v.size() / 2];
}

TEST(Route, LayoutOptionsNameTheBadField) {
  RouteLayoutOptions options;
  std::string why;
  EXPECT_TRUE(options.IsValid(&why)) << why;
  options.ground.cell_m = 0.0;
  EXPECT_FALSE(options.IsValid(&why));
  EXPECT_NE(why.find("cell_m"), std::string::npos) << why;
}

TEST(Route, GroundTruthWrittenIsTheInputExactly) {
  const SequenceGenerator& g = Clone("00", 3);
  const RouteInput input = Route("00");
  ASSERT_EQ(g.num_frames(), 3);
  const fs::path root = fs::temp_directory_path() / ("galimo-route-test-" + std::to_string(::getpid()));
  WriteOptions write;
  write.root = root;
  write.corner_samples = 0;
  ASSERT_TRUE(WriteSequence(g, write).ok());
  const StatusOr<Trajectory> written = ReadPoses(root / "poses" / "00.txt");
  ASSERT_TRUE(written.ok()) << written.message();
  ASSERT_EQ(written->size(), 3u);
  for (size_t i = 0; i < 3; ++i) EXPECT_TRUE((*written)[i].matrix() == input.T_cam0_cami[i].matrix()) << "frame " << i;
  fs::remove_all(root);
}

TEST(Route, CameraPosesFollowTheInputAndFramesDoNotDependOnTheThreadCount) {
  const SequenceGenerator& g = Clone("00", 3);
  const RouteInput input = Route("00");
  // Tr's rotation is not quite orthonormal: invert as a matrix, not as an isometry. The sensors
  // ride lower by frame_lift_m (millimetres on a first pass).
  const Eigen::Matrix4d T_cam0_world = g.T_world_cam(0).matrix().inverse();
  const std::vector<double>& lift = g.route_layout()->frame_lift_m;
  for (int i = 0; i < 3; ++i) {
    const Eigen::Matrix4d relative = T_cam0_world * g.T_world_cam(i).matrix();
    const Eigen::Matrix4d given = input.T_cam0_cami[0].matrix().inverse() * input.T_cam0_cami[i].matrix();
    EXPECT_LT((relative.topLeftCorner<3, 3>() - given.topLeftCorner<3, 3>()).cwiseAbs().maxCoeff(), 1e-9) << "frame " << i;
    EXPECT_LT((relative.col(3) - given.col(3)).norm(), std::abs(lift[i] - lift[0]) + 1e-9) << "frame " << i;
    EXPECT_LT(std::abs(lift[i]), 0.05);
  }
  const SynthFrame one = g.Render(1, 1), two = g.Render(1, 2);
  EXPECT_EQ(one.camera.image, two.camera.image);
  EXPECT_EQ(one.lidar.points, two.lidar.points);
}

// Lateral distance of each frame's ground point from its lane on the fitted route [m].
std::vector<double> LaneErrors(const SequenceGenerator& g) {
  const RouteLayout& layout = *g.route_layout();
  std::vector<double> errors;
  for (size_t i = 0; i < layout.frame_ground.size(); ++i) {
    // The segment under the frame or a neighbour (a frame near a joint may project past its ends).
    double error = 1e9;
    const int m = layout.frame_segment[i];
    for (int k = std::max(0, m - 1); k <= std::min<int>(layout.segments.size() - 1, m + 1); ++k) {
      const RoadProjection p = ProjectOntoSegment(layout.segments[k], layout.frame_ground[i].head<2>());
      error = std::min(error, std::abs(p.d_m - layout.frame_lane_m[i]));
    }
    errors.push_back(error);
  }
  return errors;
}

TEST(Route, EgoLaneStaysOnTheFittedRoad) {
  for (const std::string sequence : {"00", "01", "04"}) {
    const SequenceGenerator& g = Clone(sequence);
    EXPECT_EQ(g.num_frames(), static_cast<int>(Route(sequence).T_cam0_cami.size()));  // 4541 for 00
    const std::vector<double> errors = LaneErrors(g);
    const double max = *std::max_element(errors.begin(), errors.end());
    std::cout << "[ route    ] " << sequence << ": lane error max " << max << " m, median " << Median(errors) << " m\n";
    EXPECT_LT(max, 0.3) << sequence;  // lanes are 3.5 m wide
    // The ego's ground point is asphalt of the road under it.
    const RouteLayout& layout = *g.route_layout();
    for (size_t i = 0; i < layout.frame_ground.size(); i += 7) {
      const RoadProjection p = g.world().roads().Nearest(layout.frame_ground[i].head<2>());
      ASSERT_GE(p.segment, 0);
      const int profile = g.world().roads().segments()[p.segment].profile;
      EXPECT_LT(p.distance_m, g.world().profile(profile).road_half_width_m - 0.9) << sequence << " frame " << i;
    }
  }
}

TEST(Route, GroundFollowsTheHeightOfTheDrive) {
  for (const std::string sequence : {"00", "01"}) {
    const SequenceGenerator& g = Clone(sequence);
    const RouteLayout& layout = *g.route_layout();
    double lo = 1e9, hi = -1e9, first_pass = 0.0, revisit = 0.0;
    for (size_t i = 0; i < layout.frame_ground.size(); ++i) {
      const Eigen::Vector3d& p = layout.frame_ground[i];
      lo = std::min(lo, p.z());
      hi = std::max(hi, p.z());
      EXPECT_NEAR(layout.frame_lift_m[i], p.z() - g.world().ground().Height(p.head<2>()), 1e-12);
      double& worst = layout.revisit[layout.frame_segment[i]] ? revisit : first_pass;
      worst = std::max(worst, std::abs(layout.frame_lift_m[i]));
    }
    std::cout << "[ route    ] " << sequence << ": height range " << hi - lo << " m, ground below the given poses by at most "
              << first_pass << " m (first passes), " << revisit << " m (revisits)\n";
    EXPECT_GT(hi - lo, sequence == "00" ? 15.0 : 50.0);
    EXPECT_LT(first_pass, 0.1) << sequence;
    EXPECT_LT(revisit, 3.0) << sequence;  // KITTI's own height drift at 00's loop closures
  }
}

// The frame of a drive where the ground track is steepest (over +- 10 frames).
int SteepestFrame(const RouteLayout& layout) {
  int best = 10;
  double best_slope = 0.0;
  for (int i = 10; i + 10 < static_cast<int>(layout.frame_ground.size()); ++i) {
    const Eigen::Vector3d d = layout.frame_ground[i + 10] - layout.frame_ground[i - 10];
    const double slope = std::abs(d.z()) / std::max(1.0, d.head<2>().norm());
    if (slope > best_slope) best_slope = slope, best = i;
  }
  return best;
}

TEST(Route, LidarSeesTheRoadUnderTheCarAtTheMountingHeightOnASlope) {
  const SequenceGenerator& full = Clone("01");
  const int frame = SteepestFrame(*full.route_layout());
  const Eigen::Vector3d d = full.route_layout()->frame_ground[frame + 10] - full.route_layout()->frame_ground[frame - 10];
  const double slope = d.z() / d.head<2>().norm();
  const LidarSweep sweep = full.ScanLidar(frame, 2);
  std::vector<double> z;
  for (size_t k = 0; k < sweep.points.size(); ++k) {
    const Eigen::Vector4f& p = sweep.points[k];
    if (sweep.labels[k] == kLabelRoad && std::abs(p.x()) < 10.0 && std::abs(p.y()) < 3.0) z.push_back(p.z());
  }
  ASSERT_GT(z.size(), 100u);
  std::cout << "[ route    ] 01 frame " << frame << " (slope " << 100.0 * slope << " %): road below the LIDAR at "
            << Median(z) << " m (" << z.size() << " points within 10 m)\n";
  EXPECT_GT(std::abs(slope), 0.02);
  EXPECT_NEAR(Median(z), -1.73, 0.05);
}

TEST(Route, AStreetPassedTwiceHasOneSetOfObjects) {
  const SequenceGenerator& g = Clone("00");
  const RouteLayout& layout = *g.route_layout();
  const auto& ground = layout.frame_ground;
  // The first frame that comes back within 3 m of a frame 500 or more before it.
  int first = -1, again = -1;
  for (int j = 500; j < static_cast<int>(ground.size()) && again < 0; ++j) {
    for (int i = 0; i + 500 <= j; ++i) {
      if ((ground[i] - ground[j]).head<2>().norm() < 3.0) {
        first = i, again = j;
        break;
      }
    }
  }
  ASSERT_GE(again, 0);
  EXPECT_TRUE(layout.revisit[layout.frame_segment[again]]);
  EXPECT_FALSE(layout.revisit[layout.frame_segment[first]]);
  const double gap = (ground[first] - ground[again]).head<2>().norm();
  auto near = [&](int frame, double radius) {
    std::set<size_t> ids;
    const std::vector<Primitive>& statics = g.world().statics();
    for (size_t k = 0; k < statics.size(); ++k) {
      if (statics[k].label != kLabelBuilding && statics[k].label != kLabelVegetation && statics[k].label != kLabelCar) continue;
      if ((statics[k].center - ground[frame]).head<2>().norm() < radius) ids.insert(k);
    }
    return ids;
  };
  // What stands within 30 m of the first pass stands within 30 m + gap of the second, and back.
  const std::set<size_t> a = near(first, 30.0), a_wide = near(first, 30.0 + gap);
  const std::set<size_t> b = near(again, 30.0), b_wide = near(again, 30.0 + gap);
  std::cout << "[ route    ] 00 frames " << first << " and " << again << " (" << gap << " m apart): " << a.size()
            << " and " << b.size() << " objects within 30 m\n";
  EXPECT_GT(a.size(), 10u);
  EXPECT_TRUE(std::includes(b_wide.begin(), b_wide.end(), a.begin(), a.end()));
  EXPECT_TRUE(std::includes(a_wide.begin(), a_wide.end(), b.begin(), b.end()));
  // No second set: no two buildings or parked car bodies overlap anywhere near (fences, hedges
  // and walls are runs of boxes that overlap at their joints by design; the parts of one vehicle,
  // which share its seed, overlap each other).
  const std::set<size_t> around = near(again, 80.0);
  const std::vector<Primitive>& statics = g.world().statics();
  for (size_t x : around) {
    for (size_t y : around) {
      if (x >= y || statics[x].material != statics[y].material || statics[x].seed == statics[y].seed) continue;
      const Material m = statics[x].material;
      if (m != Material::kPlaster && m != Material::kBrick && m != Material::kCarBody) continue;
      EXPECT_FALSE(FootprintsOverlap(statics[x], statics[y], 0.1)) << "primitives " << x << " and " << y;
    }
  }
}

// The road network's grid search (candidates nearest first, stopping at the first bound beyond
// the best) finds what projecting onto every segment finds, bit for bit, on the 00 clone's
// hundreds of segments: points every 1.3 m across the streets and beyond, at every 25th frame.
TEST(Route, NearestRoadEqualsTheSearchOverEverySegment) {
  const SequenceGenerator& g = Clone("00");
  const RoadNetwork& roads = g.world().roads();
  const std::vector<RoadSegment>& segments = roads.segments();
  ASSERT_GT(segments.size(), 100u);
  std::vector<SegmentGeometry> geometry;
  for (const RoadSegment& seg : segments) geometry.emplace_back(seg);
  const RouteLayout& layout = *g.route_layout();
  int points = 0, on_road = 0;
  for (size_t f = 0; f < layout.frame_ground.size(); f += 25) {
    for (double dx = -40.0; dx <= 40.0; dx += 1.3) {
      for (double dy : {-31.7, -12.1, -5.3, -0.4, 3.9, 8.8, 19.5}) {
        const Eigen::Vector2d p = layout.frame_ground[f].head<2>() + Eigen::Vector2d(dx, dy);
        RoadProjection want;
        want.distance_m = 60.0;  // the reach of route worlds
        for (size_t i = 0; i < segments.size(); ++i) {
          const RoadProjection proj = ProjectOntoSegment(segments[i], geometry[i], p);
          if (proj.distance_m < want.distance_m) {
            want = proj;
            want.segment = static_cast<int>(i);
          }
        }
        const RoadProjection got = roads.Nearest(p);
        ++points;
        on_road += want.segment >= 0 && want.distance_m < 6.0;
        ASSERT_EQ(got.segment, want.segment) << "frame " << f << " point " << p.transpose();
        ASSERT_EQ(got.distance_m, want.distance_m) << "frame " << f << " point " << p.transpose();
        ASSERT_EQ(got.s_m, want.s_m) << "frame " << f;
        ASSERT_EQ(got.d_m, want.d_m) << "frame " << f;
      }
    }
  }
  EXPECT_GT(points, 50000);
  EXPECT_GT(on_road, points / 20);
}

TEST(Route, NothingStandsOrDrivesInTheEgosWay) {
  for (const std::string sequence : {"00", "01"}) {
    const SequenceGenerator& g = Clone(sequence);
    const std::vector<Primitive>& statics = g.world().statics();
    int blocked_frames = 0;
    for (int i = 0; i < g.num_frames(); ++i) {
      const double t = g.times_s()[i];
      const Eigen::Vector3d c = g.motion().T_world_velo(t).translation();
      bool blocked = false;
      // The ego car: about 0.9 m either side of the Velodyne, up to the sensor head (2 m).
      for (const Primitive& q : statics) {
        const double bottom = q.center.z() - q.half.z() - g.world().ground().Height(q.center.head<2>());
        const bool in = bottom < 2.0 && FootprintDistance(q, c.head<2>()) < 1.0;
        if (in && !blocked) {
          ADD_FAILURE() << sequence << " frame " << i << ": static primitive of label " << int(q.label) << ", material "
                        << int(q.material) << ", shape " << int(q.shape) << " at " << q.center.transpose();
        }
        blocked = blocked || in;
      }
      const SceneSnapshot snap = g.world().Snapshot(t, g.motion().RouteS(t), c, 10.0);
      for (const Primitive& q : snap.dynamic) {
        const bool in = FootprintDistance(q, c.head<2>()) < 1.0;
        if (in && !blocked) ADD_FAILURE() << sequence << " frame " << i << ": a vehicle at " << q.center.transpose();
        blocked = blocked || in;
      }
      blocked_frames += blocked;
    }
    EXPECT_EQ(blocked_frames, 0) << sequence;
  }
}

// The clone's traffic drives clear of what stands along its streets: no part of a moving vehicle
// near the ego has its centre inside the footprint of a static primitive lower than a car, at
// every 10th frame.
TEST(Route, TrafficDrivesClearOfWhatStandsAlongTheRoute) {
  const SequenceGenerator& g = Clone("00");
  // Low statics by every 10 m cell their footprint's bounding circle touches.
  std::map<std::pair<int, int>, std::vector<const Primitive*>> cells;
  auto cell = [](double x, double y) {
    return std::make_pair(static_cast<int>(std::floor(x / 10.0)), static_cast<int>(std::floor(y / 10.0)));
  };
  for (const Primitive& q : g.world().statics()) {
    if (q.center.z() - q.half.z() - g.world().ground().Height(q.center.head<2>()) >= 1.5) continue;
    const double r = q.BoundingRadiusXY();
    const auto [x0, y0] = cell(q.center.x() - r, q.center.y() - r);
    const auto [x1, y1] = cell(q.center.x() + r, q.center.y() + r);
    for (int x = x0; x <= x1; ++x) {
      for (int y = y0; y <= y1; ++y) cells[{x, y}].push_back(&q);
    }
  }
  int parts = 0, collisions = 0;
  for (int i = 0; i < g.num_frames(); i += 10) {
    const double t = g.times_s()[i];
    const Eigen::Vector3d c = g.motion().T_world_velo(t).translation();
    const SceneSnapshot snap = g.world().Snapshot(t, g.motion().RouteS(t), c, 80.0);
    for (const Primitive& part : snap.dynamic) {
      ++parts;
      const Eigen::Vector2d p = part.center.head<2>();
      const auto it = cells.find(cell(p.x(), p.y()));
      if (it == cells.end()) continue;
      for (const Primitive* q : it->second) {
        if (FootprintDistance(*q, p) > 0.0) continue;
        if (collisions++ < 5) {
          ADD_FAILURE() << "frame " << i << ": a vehicle part at " << p.transpose() << " inside a static primitive of label "
                        << int(q->label) << " at " << q->center.transpose();
        }
      }
    }
  }
  EXPECT_GT(parts, 1000);
  EXPECT_EQ(collisions, 0);
}

TEST(Route, SceneKindFollowsSpeedAndCurvature) {
  auto share = [](const SequenceGenerator& g, Scenario kind) {
    const RouteLayout& layout = *g.route_layout();
    double of_kind = 0.0, all = 0.0;
    for (size_t m = 0; m < layout.segments.size(); ++m) {
      all += layout.segments[m].length_m;
      if (layout.kind[m] == kind) of_kind += layout.segments[m].length_m;
    }
    return of_kind / all;
  };
  std::cout << "[ route    ] highway share: 01 " << share(Clone("01"), Scenario::kHighway) << ", 00 "
            << share(Clone("00"), Scenario::kHighway) << "; suburban share of 00 " << share(Clone("00"), Scenario::kSuburban) << "\n";
  EXPECT_GT(share(Clone("01"), Scenario::kHighway), 0.6);  // 01 begins and ends on ramps
  EXPECT_LT(share(Clone("00"), Scenario::kHighway), 0.05);
}

TEST(SynthCommand, RouteErrorsNameTheFileAndAreDataOrUsageErrors) {
  const fs::path dir = fs::temp_directory_path() / ("galimo-route-cli-" + std::to_string(::getpid()));
  fs::create_directories(dir);
  std::ofstream(dir / "bad.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 x 0 1 0 0 0 0 1 0\n";
  std::ofstream(dir / "one.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n";
  std::ofstream(dir / "two.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 1\n";
  std::ofstream(dir / "times.txt") << "0\n0.1\n0.2\n";
  auto run = [&](const std::string& args) {
    std::vector<std::string> argv = {GALIMO_BINARY, "synth", "--out", (dir / "out").string()};
    std::istringstream words(args);
    for (std::string w; words >> w;) argv.push_back(w);
    return testing::RunChild(argv, 60000);
  };
  const testing::CommandResult bad = run("--route " + (dir / "bad.txt").string());
  EXPECT_EQ(bad.exit_code, 1);
  EXPECT_NE(bad.err.find("bad.txt"), std::string::npos) << bad.err;
  EXPECT_NE(bad.err.find("2"), std::string::npos) << bad.err;  // the line
  const testing::CommandResult one = run("--route " + (dir / "one.txt").string());
  EXPECT_EQ(one.exit_code, 1);
  EXPECT_NE(one.err.find("at least 2"), std::string::npos) << one.err;
  const testing::CommandResult times = run("--route " + (dir / "two.txt").string() + " --times " + (dir / "times.txt").string());
  EXPECT_EQ(times.exit_code, 1);
  EXPECT_NE(times.err.find("3 times for 2 poses"), std::string::npos) << times.err;
  EXPECT_EQ(run("--route " + (dir / "two.txt").string() + " --frames 5").exit_code, 2);
  EXPECT_EQ(run("--times " + (dir / "times.txt").string()).exit_code, 2);
  EXPECT_EQ(run("--route " + (dir / "missing.txt").string()).exit_code, 1);
  // Given times are written as given; two poses at one place (standing) are a route too.
  std::ofstream(dir / "still.txt") << "1 0 0 0 0 1 0 0 0 0 1 0\n1 0 0 0 0 1 0 0 0 0 1 0\n";
  std::ofstream(dir / "two_times.txt") << "0.25\n0.3537\n";
  EXPECT_EQ(run("--route " + (dir / "still.txt").string() + " --times " + (dir / "two_times.txt").string()).exit_code, 0);
  const StatusOr<std::vector<double>> written = ReadTimes(dir / "out" / "sequences" / "00" / "times.txt");
  ASSERT_TRUE(written.ok()) << written.message();
  EXPECT_EQ(*written, (std::vector<double>{0.25, 0.3537}));
  const testing::CommandResult help = testing::RunChild({GALIMO_BINARY, "synth", "--help"}, 60000);
  EXPECT_NE(help.out.find("--route"), std::string::npos);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace galimo::synth
