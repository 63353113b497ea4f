// The whole frontend on the real KITTI fixture (first 5 frames of sequence 00, no labels).

#include <cmath>
#include <map>

#include <Eigen/SVD>
#include <gtest/gtest.h>
#include <opencv2/core/utility.hpp>

#include "common/random.hpp"
#include "tests/frontend/test_util.hpp"
#include "worker/limo/frontend.hpp"
#include "worker/limo/track_cache.hpp"

namespace galimo {
namespace {

using testing::FixtureRoot;
using testing::ReadBytes;
using testing::TempDir;
using testing::WriteBytes;

class FrontendKitti : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    StatusOr<KittiSequence> sequence = KittiSequence::Open(FixtureRoot(), "00");
    ASSERT_TRUE(sequence.ok()) << sequence.message();
    sequence_ = new KittiSequence(*sequence);
    StatusOr<FrontendSequence> tracks = RunFrontend(*sequence_, FrontendOptions{});
    ASSERT_TRUE(tracks.ok()) << tracks.message();
    tracks_ = new FrontendSequence(std::move(*tracks));
  }
  static void TearDownTestSuite() {
    delete tracks_;
    delete sequence_;
  }
  static KittiSequence* sequence_;
  static FrontendSequence* tracks_;
};
KittiSequence* FrontendKitti::sequence_ = nullptr;
FrontendSequence* FrontendKitti::tracks_ = nullptr;

Eigen::Vector3d Point(const TrackObservation& o, const CameraIntrinsics& k) {
  return k.BackProject(o.u, o.v, o.depth_m);
}

// Kabsch: T minimising sum |a_i - T b_i|^2.
Eigen::Isometry3d Kabsch(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b) {
  Eigen::Vector3d ca = Eigen::Vector3d::Zero(), cb = Eigen::Vector3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) {
    ca += a[i];
    cb += b[i];
  }
  ca /= a.size();
  cb /= b.size();
  Eigen::Matrix3d h = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < a.size(); ++i) h += (b[i] - cb) * (a[i] - ca).transpose();
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(h, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d d = Eigen::Matrix3d::Identity();
  d(2, 2) = (svd.matrixV() * svd.matrixU().transpose()).determinant() < 0 ? -1 : 1;
  Eigen::Isometry3d t = Eigen::Isometry3d::Identity();
  t.linear() = svd.matrixV() * d * svd.matrixU().transpose();
  t.translation() = ca - t.linear() * cb;
  return t;
}

// RANSAC over 3-point Kabsch fits (0.3 m inlier threshold), refit on the inliers.
Eigen::Isometry3d RobustRigid(const std::vector<Eigen::Vector3d>& a, const std::vector<Eigen::Vector3d>& b,
                              int* inliers) {
  Rng rng(11);
  std::vector<int> best;
  for (int it = 0; it < 300; ++it) {
    std::vector<Eigen::Vector3d> sa, sb;
    for (int s = 0; s < 3; ++s) {
      const auto i = rng.UniformIndex(a.size());
      sa.push_back(a[i]);
      sb.push_back(b[i]);
    }
    const Eigen::Isometry3d t = Kabsch(sa, sb);
    std::vector<int> in;
    for (std::size_t i = 0; i < a.size(); ++i) {
      if ((a[i] - t * b[i]).norm() < 0.3) in.push_back(int(i));
    }
    if (in.size() > best.size()) best = in;
  }
  std::vector<Eigen::Vector3d> ia, ib;
  for (const int i : best) {
    ia.push_back(a[i]);
    ib.push_back(b[i]);
  }
  *inliers = static_cast<int>(best.size());
  return Kabsch(ia, ib);
}

TEST_F(FrontendKitti, ShapeOfTheResult) {
  EXPECT_EQ(tracks_->sequence, "00");
  EXPECT_EQ(tracks_->dataset_fingerprint, sequence_->fingerprint());
  EXPECT_EQ(tracks_->image_width, 1241);
  EXPECT_EQ(tracks_->image_height, 376);
  EXPECT_FALSE(tracks_->has_labels);
  ASSERT_EQ(tracks_->frames.size(), 5u);
  std::map<std::uint64_t, int> last_frame;
  for (int k = 0; k < 5; ++k) {
    EXPECT_EQ(tracks_->frames[k].time_s, sequence_->times()[k]);
    const auto& obs = tracks_->frames[k].observations;
    for (std::size_t i = 0; i < obs.size(); ++i) {
      if (i > 0) ASSERT_LT(obs[i - 1].track_id, obs[i].track_id);
      EXPECT_EQ(obs[i].label, kNoLabel);
      EXPECT_TRUE(obs[i].u >= 0 && obs[i].u < 1241 && obs[i].v >= 0 && obs[i].v < 376);
      EXPECT_EQ(obs[i].depth_kind == DepthKind::kNone, obs[i].depth_m == 0.0f);
      if (obs[i].depth_kind != DepthKind::kNone) EXPECT_LE(obs[i].depth_m, 30.0f);
      // A track ends at its first miss: its frames are consecutive.
      auto it = last_frame.find(obs[i].track_id);
      if (it != last_frame.end()) EXPECT_EQ(it->second, k - 1) << obs[i].track_id;
      last_frame[obs[i].track_id] = k;
    }
  }
}

TEST_F(FrontendKitti, AtLeast1000TracksPerFrameAnd15PercentWithDepth) {
  for (int k = 1; k < 5; ++k) {
    const auto& obs = tracks_->frames[k].observations;
    int with_depth = 0;
    for (const TrackObservation& o : obs) with_depth += o.depth_kind != DepthKind::kNone;
    EXPECT_GE(obs.size(), 1000u) << "frame " << k;
    EXPECT_GE(with_depth, 0.15 * obs.size()) << "frame " << k;
  }
}

TEST_F(FrontendKitti, RigidMotionFromDepthPairsIsPlausible) {
  const CameraIntrinsics k = tracks_->intrinsics;
  for (int f = 0; f + 1 < 5; ++f) {
    std::map<std::uint64_t, Eigen::Vector3d> before;
    for (const TrackObservation& o : tracks_->frames[f].observations) {
      if (o.depth_kind != DepthKind::kNone) before[o.track_id] = Point(o, k);
    }
    std::vector<Eigen::Vector3d> a, b;  // a: frame f, b: frame f + 1, same track
    for (const TrackObservation& o : tracks_->frames[f + 1].observations) {
      auto it = before.find(o.track_id);
      if (o.depth_kind == DepthKind::kNone || it == before.end()) continue;
      a.push_back(it->second);
      b.push_back(Point(o, k));
    }
    EXPECT_GE(a.size(), 150u) << "frames " << f << "-" << f + 1;
    int inliers = 0;
    const Eigen::Isometry3d T_f_f1 = RobustRigid(a, b, &inliers);
    const double angle_deg = Eigen::AngleAxisd(T_f_f1.linear()).angle() * 180 / M_PI;
    EXPECT_GT(T_f_f1.translation().z(), 0.55) << f;
    EXPECT_LT(T_f_f1.translation().z(), 0.95) << f;
    EXPECT_LT(std::hypot(T_f_f1.translation().x(), T_f_f1.translation().y()), 0.1) << f;
    EXPECT_LT(angle_deg, 1.0) << f;
    EXPECT_GT(inliers, 0.5 * a.size()) << f;
    std::printf("frames %d-%d: %zu depth pairs, %d inliers, forward %.3f m, rotation %.3f deg\n", f,
                f + 1, a.size(), inliers, T_f_f1.translation().z(), angle_deg);
  }
}

TEST_F(FrontendKitti, CacheIsByteIdenticalAcrossRunsAndThreadCounts) {
  TempDir dir("determinism");
  const std::string fingerprint = FrontendOptionsFingerprint(FrontendOptions{});
  ASSERT_TRUE(WriteTrackCache(dir.path() / "a.tracks", *tracks_, fingerprint).ok());
  const int threads = cv::getNumThreads();
  cv::setNumThreads(threads == 1 ? 2 : 1);
  StatusOr<FrontendSequence> again = RunFrontend(*sequence_, FrontendOptions{});
  cv::setNumThreads(threads);
  ASSERT_TRUE(again.ok()) << again.message();
  ASSERT_TRUE(WriteTrackCache(dir.path() / "b.tracks", *again, fingerprint).ok());
  EXPECT_EQ(ReadBytes(dir.path() / "a.tracks"), ReadBytes(dir.path() / "b.tracks"));
}

TEST_F(FrontendKitti, LoadOrBuildUsesAValidCacheAndRebuildsAStaleOrCorruptOne) {
  TempDir dir("load-or-build");
  const FrontendOptions options;
  StatusOr<FrontendLoad> built = LoadOrBuildFrontend(*sequence_, options, dir.path());
  ASSERT_TRUE(built.ok()) << built.message();
  EXPECT_FALSE(built->from_cache);
  StatusOr<FrontendLoad> loaded = LoadOrBuildFrontend(*sequence_, options, dir.path());
  ASSERT_TRUE(loaded.ok());
  EXPECT_TRUE(loaded->from_cache);
  EXPECT_EQ(loaded->tracks.frames[3].observations.size(), tracks_->frames[3].observations.size());

  const auto file = TrackCachePath(dir.path(), *sequence_, options);
  std::string bytes = ReadBytes(file);
  bytes[bytes.size() / 2] ^= 0x01;
  WriteBytes(file, bytes);
  StatusOr<FrontendLoad> rebuilt = LoadOrBuildFrontend(*sequence_, options, dir.path());
  ASSERT_TRUE(rebuilt.ok());
  EXPECT_FALSE(rebuilt->from_cache);
  EXPECT_TRUE(ReadTrackCache(file, sequence_->fingerprint(), FrontendOptionsFingerprint(options)).ok());

  // A stale cache under the expected name (written for other options) is not used either.
  FrontendOptions other;
  other.depth.max_depth_m = 20;
  ASSERT_TRUE(WriteTrackCache(file, tracks_[0], FrontendOptionsFingerprint(other)).ok());
  StatusOr<FrontendLoad> after_stale = LoadOrBuildFrontend(*sequence_, options, dir.path());
  ASSERT_TRUE(after_stale.ok());
  EXPECT_FALSE(after_stale->from_cache);
  EXPECT_NE(TrackCachePath(dir.path(), *sequence_, other), file);
}

TEST_F(FrontendKitti, InvalidOptionsAreRejectedNamingTheField) {
  FrontendOptions options;
  options.depth.min_points = 1;
  StatusOr<FrontendSequence> result = RunFrontend(*sequence_, options);
  ASSERT_FALSE(result.ok());
  EXPECT_NE(result.message().find("depth.min_points"), std::string::npos) << result.message();
}

// A private copy of the fixture to damage.
class DamagedFixture : public ::testing::Test {
 protected:
  DamagedFixture() : dir_("damaged") {
    std::filesystem::copy(FixtureRoot(), dir_.path(), std::filesystem::copy_options::recursive);
  }
  std::filesystem::path Seq() const { return dir_.path() / "sequences" / "00"; }
  // The error of opening or running the damaged copy ("" when both succeed).
  std::string Error() const {
    StatusOr<KittiSequence> sequence = KittiSequence::Open(dir_.path(), "00");
    if (!sequence.ok()) return sequence.message();
    StatusOr<FrontendSequence> tracks = RunFrontend(*sequence, FrontendOptions{});
    return tracks.ok() ? "" : tracks.message();
  }
  TempDir dir_;
};

TEST_F(DamagedFixture, TruncatedScanIsNamed) {
  const auto scan = Seq() / "velodyne" / "000002.bin";
  std::filesystem::resize_file(scan, std::filesystem::file_size(scan) - 7);
  EXPECT_NE(Error().find("000002.bin"), std::string::npos) << Error();
}

TEST_F(DamagedFixture, UndecodableImageIsNamed) {
  const auto image = Seq() / "image_0" / "000003.png";
  WriteBytes(image, std::string(std::filesystem::file_size(image), 'x'));
  EXPECT_NE(Error().find("000003.png"), std::string::npos) << Error();
}

TEST_F(DamagedFixture, MissingImageIsNamed) {
  std::filesystem::remove(Seq() / "image_0" / "000004.png");
  const std::string error = Error();
  EXPECT_FALSE(error.empty());
  EXPECT_NE(error.find("image_0"), std::string::npos) << error;
}

TEST_F(DamagedFixture, WrongCalibrationIsNamed) {
  WriteBytes(Seq() / "calib.txt", "P0: 1 2 3\n");
  EXPECT_NE(Error().find("calib.txt"), std::string::npos) << Error();
}

}  // namespace
}  // namespace galimo
