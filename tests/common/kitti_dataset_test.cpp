#include "common/kitti/kitti_dataset.hpp"

#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <string>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/random.hpp"
#include "tests/common/temp_dir.hpp"

namespace galimo {
namespace {
namespace fs = std::filesystem;
using ::galimo::testing::TempDir;

const fs::path kFixtureRoot = fs::path(GALIMO_FIXTURES_DIR) / "kitti" / "seq00_first5";

bool Contains(const std::string& text, const std::string& part) {
  return text.find(part) != std::string::npos;
}

void WriteText(const fs::path& file, const std::string& text) {
  std::ofstream out(file, std::ios::binary | std::ios::trunc);
  out << text;
}

std::string ReadText(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

cv::Mat GreyImage(int cols, int rows) {
  cv::Mat image(rows, cols, CV_8UC1);
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < cols; ++c) image.at<unsigned char>(r, c) = static_cast<unsigned char>(r * 7 + c);
  }
  return image;
}

LidarScan SmallScan(int frame) {
  LidarScan scan;
  for (int i = 0; i < 10; ++i) scan.push_back({float(i), float(frame), -1.5f, 0.25f});
  return scan;
}

// A tiny but complete dataset root: sequence "07" with `frames` frames, fixture calib, 32x24 images.
class TinyDataset : public ::testing::Test {
 protected:
  static constexpr int kFrames = 4;
  static constexpr const char* kName = "07";

  void SetUp() override {
    fs::create_directories(dir() / "image_0");
    fs::create_directories(dir() / "velodyne");
    fs::copy_file(kFixtureRoot / "sequences/00/calib.txt", dir() / "calib.txt");
    std::vector<double> times;
    Trajectory poses;
    for (int i = 0; i < kFrames; ++i) {
      ASSERT_TRUE(cv::imwrite(image(i).string(), GreyImage(32, 24)));
      ASSERT_TRUE(WriteScan(scan(i), SmallScan(i)).ok());
      times.push_back(0.1 * i);
      poses.push_back(Eigen::Isometry3d(Eigen::Translation3d(0, 0, 0.8 * i)));
    }
    ASSERT_TRUE(WriteTimes(dir() / "times.txt", times).ok());
    ASSERT_TRUE(WritePoses(poses_file(), poses).ok());
  }

  fs::path root() const { return temp_.path(); }
  fs::path dir() const { return root() / "sequences" / kName; }
  fs::path image(int frame) const { return dir() / "image_0" / (FrameFileStem(frame) + ".png"); }
  fs::path scan(int frame) const { return dir() / "velodyne" / (FrameFileStem(frame) + ".bin"); }
  fs::path poses_file() const { return root() / "poses" / (std::string(kName) + ".txt"); }

  StatusOr<KittiSequence> Open() const { return KittiSequence::Open(root(), kName); }

  // Open must fail with a message containing every part.
  void ExpectOpenError(const std::vector<std::string>& parts) const {
    const StatusOr<KittiSequence> sequence = Open();
    ASSERT_FALSE(sequence.ok());
    for (const std::string& part : parts) {
      EXPECT_TRUE(Contains(sequence.message(), part)) << "'" << part << "' not in: " << sequence.message();
    }
  }

  TempDir temp_;
};

// ------------------------------------------------------------------------------------------------
// The real fixture.

TEST(KittiFixture, OpensTheFirstFiveFramesOfSequence00) {
  const StatusOr<KittiSequence> sequence = KittiSequence::Open(kFixtureRoot, "00");
  ASSERT_TRUE(sequence.ok()) << sequence.message();
  EXPECT_EQ(sequence->num_frames(), 5);
  EXPECT_FALSE(sequence->has_labels());
  ASSERT_TRUE(sequence->has_ground_truth());
  EXPECT_EQ(sequence->ground_truth().size(), 5u);
  EXPECT_DOUBLE_EQ(sequence->ground_truth()[4].translation().z(), 3.432648);
  EXPECT_DOUBLE_EQ(sequence->times()[1], 0.1037359);

  const KittiCalibration& calib = sequence->calibration();
  EXPECT_DOUBLE_EQ(calib.intrinsics().fx, 718.856);
  EXPECT_DOUBLE_EQ(calib.intrinsics().fy, 718.856);
  EXPECT_DOUBLE_EQ(calib.intrinsics().cx, 607.1928);
  EXPECT_DOUBLE_EQ(calib.intrinsics().cy, 185.2157);
  EXPECT_DOUBLE_EQ(calib.P[1](0, 3), -386.1448);
  EXPECT_DOUBLE_EQ(calib.P[2](2, 3), 3.779761e-03);
  EXPECT_DOUBLE_EQ(calib.T_cam0_velo(0, 0), 4.276802385584e-04);
  EXPECT_DOUBLE_EQ(calib.T_cam0_velo(0, 1), -9.999672484946e-01);
  EXPECT_DOUBLE_EQ(calib.T_cam0_velo(2, 3), -2.921968648686e-01);
  EXPECT_DOUBLE_EQ(calib.T_cam0_velo(3, 3), 1.0);

  EXPECT_EQ(sequence->image_cols(), 1241);
  EXPECT_EQ(sequence->image_rows(), 376);
  for (int frame = 0; frame < 5; ++frame) {
    const StatusOr<cv::Mat> image = sequence->LoadImage(frame);
    ASSERT_TRUE(image.ok()) << image.message();
    EXPECT_EQ(image->cols, 1241);
    EXPECT_EQ(image->rows, 376);
    EXPECT_EQ(image->type(), CV_8UC1);
    const StatusOr<LidarScan> scan = sequence->LoadScan(frame);
    ASSERT_TRUE(scan.ok()) << scan.message();
    EXPECT_GT(scan->size(), 110000u);
    EXPECT_LT(scan->size(), 130000u);
  }
  EXPECT_EQ(sequence->fingerprint().size(), 16u);
}

// A copy of the fixture: small files copied, images and scans linked (never written into).
void LinkFixtureCopy(const fs::path& root) {
  const fs::path from = kFixtureRoot / "sequences/00";
  const fs::path to = root / "sequences/00";
  fs::create_directories(to / "image_0");
  fs::create_directories(to / "velodyne");
  fs::create_directories(root / "poses");
  fs::copy_file(from / "calib.txt", to / "calib.txt");
  fs::copy_file(from / "times.txt", to / "times.txt");
  fs::copy_file(kFixtureRoot / "poses/00.txt", root / "poses/00.txt");
  for (int i = 0; i < 5; ++i) {
    const std::string stem = FrameFileStem(i);
    fs::create_symlink(from / "image_0" / (stem + ".png"), to / "image_0" / (stem + ".png"));
    fs::create_symlink(from / "velodyne" / (stem + ".bin"), to / "velodyne" / (stem + ".bin"));
  }
}

std::string FingerprintOf(const fs::path& root) {
  const StatusOr<KittiSequence> sequence = KittiSequence::Open(root, "00");
  EXPECT_TRUE(sequence.ok()) << sequence.message();
  return sequence.ok() ? sequence->fingerprint() : "";
}

TEST(KittiFixture, FingerprintIsStableAndChangesWithTheData) {
  const std::string original = FingerprintOf(kFixtureRoot);
  EXPECT_EQ(FingerprintOf(kFixtureRoot), original);
  TempDir temp;
  LinkFixtureCopy(temp.path());
  const fs::path dir = temp.path() / "sequences/00";
  EXPECT_EQ(FingerprintOf(temp.path()), original) << "same data elsewhere: same fingerprint";

  const std::string times = ReadText(dir / "times.txt");
  std::string edited = times;
  const std::size_t last_time = edited.rfind("4.146917e-01");  // frame 4: 0.4146917 -> 0.4146918
  ASSERT_NE(last_time, std::string::npos);
  edited[last_time + 7] = '8';
  WriteText(dir / "times.txt", edited);
  const std::string times_edited = FingerprintOf(temp.path());
  EXPECT_NE(times_edited, original);
  WriteText(dir / "times.txt", times);
  EXPECT_EQ(FingerprintOf(temp.path()), original);

  const fs::path scan = dir / "velodyne/000004.bin";
  std::string bytes = ReadText(scan);
  bytes.resize(bytes.size() - 16);  // one point less
  fs::remove(scan);
  WriteText(scan, bytes);
  const std::string scan_edited = FingerprintOf(temp.path());
  EXPECT_NE(scan_edited, original);
  EXPECT_NE(scan_edited, times_edited);

  fs::remove(temp.path() / "poses/00.txt");
  const StatusOr<KittiSequence> without_gt = KittiSequence::Open(temp.path(), "00");
  ASSERT_TRUE(without_gt.ok()) << without_gt.message();
  EXPECT_FALSE(without_gt->has_ground_truth());
  EXPECT_NE(without_gt->fingerprint(), scan_edited);
}

// ------------------------------------------------------------------------------------------------
// Defects: each one fails with a message that names the file (and line or frame).

TEST_F(TinyDataset, OpensWithLabelsAndDepthWhenPresent) {
  fs::create_directories(dir() / "labels_0");
  fs::create_directories(dir() / "depth_0");
  for (int i = 0; i < kFrames; ++i) {
    ASSERT_TRUE(cv::imwrite((dir() / "labels_0" / (FrameFileStem(i) + ".png")).string(),
                            cv::Mat(24, 32, CV_8UC1, cv::Scalar(26))));
    ASSERT_TRUE(cv::imwrite((dir() / "depth_0" / (FrameFileStem(i) + ".png")).string(),
                            cv::Mat(24, 32, CV_16UC1, cv::Scalar(256 * 12))));
  }
  const StatusOr<KittiSequence> sequence = Open();
  ASSERT_TRUE(sequence.ok()) << sequence.message();
  EXPECT_EQ(sequence->num_frames(), kFrames);
  ASSERT_TRUE(sequence->has_labels());
  ASSERT_TRUE(sequence->has_depth());
  const StatusOr<cv::Mat> labels = sequence->LoadLabels(2);
  ASSERT_TRUE(labels.ok()) << labels.message();
  EXPECT_EQ(labels->at<unsigned char>(5, 5), 26);
  const StatusOr<cv::Mat> depth = sequence->LoadDepth(3);
  ASSERT_TRUE(depth.ok()) << depth.message();
  EXPECT_EQ(depth->at<std::uint16_t>(5, 5), 256 * 12);

  ASSERT_TRUE(cv::imwrite((dir() / "depth_0/000001.png").string(), cv::Mat(24, 32, CV_8UC1)));
  const StatusOr<cv::Mat> wrong_type = sequence->LoadDepth(1);
  ASSERT_FALSE(wrong_type.ok());
  EXPECT_TRUE(Contains(wrong_type.message(), "depth_0/000001.png")) << wrong_type.message();
}

TEST_F(TinyDataset, MissingSequenceDirectory) {
  const StatusOr<KittiSequence> sequence = KittiSequence::Open(root(), "42");
  ASSERT_FALSE(sequence.ok());
  EXPECT_TRUE(Contains(sequence.message(), "sequences/42")) << sequence.message();
}

TEST_F(TinyDataset, MissingCalibOrTimes) {
  fs::rename(dir() / "calib.txt", dir() / "calib.bak");
  ExpectOpenError({"calib.txt", "missing file"});
  fs::rename(dir() / "calib.bak", dir() / "calib.txt");
  fs::remove(dir() / "times.txt");
  ExpectOpenError({"times.txt", "missing file"});
}

TEST_F(TinyDataset, MissingImageOrScanFolder) {
  fs::remove_all(dir() / "velodyne");
  ExpectOpenError({"velodyne", "missing directory"});
  fs::remove_all(dir() / "image_0");
  ExpectOpenError({"image_0", "missing directory"});
}

TEST_F(TinyDataset, ScanSizeNotAMultipleOf16) {
  WriteText(scan(2), std::string(20, '\0'));
  ExpectOpenError({"velodyne/000002.bin", "multiple of 16"});
  const StatusOr<LidarScan> direct = ReadScan(scan(2));
  ASSERT_FALSE(direct.ok());
  EXPECT_TRUE(Contains(direct.message(), "000002.bin")) << direct.message();
}

TEST_F(TinyDataset, ScanWithANonFiniteNumber) {
  LidarScan bad = SmallScan(1);
  bad[3].y = std::numeric_limits<float>::quiet_NaN();
  EXPECT_FALSE(WriteScan(scan(1), bad).ok()) << "the writer refuses it too";
  WriteText(scan(1), std::string(reinterpret_cast<const char*>(bad.data()), bad.size() * 16));
  const StatusOr<KittiSequence> sequence = Open();
  ASSERT_TRUE(sequence.ok()) << sequence.message();
  ASSERT_TRUE(sequence->LoadScan(0).ok());
  const StatusOr<LidarScan> loaded = sequence->LoadScan(1);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(Contains(loaded.message(), "velodyne/000001.bin")) << loaded.message();
  EXPECT_TRUE(Contains(loaded.message(), "point 3")) << loaded.message();
  EXPECT_TRUE(Contains(loaded.message(), "frame 1")) << loaded.message();
}

TEST_F(TinyDataset, PoseLineWithTheWrongCountOfNumbers) {
  std::string text = ReadText(poses_file());
  const std::size_t line3 = text.find('\n', text.find('\n') + 1) + 1;
  text.erase(line3, text.find(' ', line3) - line3 + 1);  // drop the first number of line 3
  WriteText(poses_file(), text);
  ExpectOpenError({"poses/07.txt:3", "expected 12 numbers, found 11"});
}

TEST_F(TinyDataset, PoseLineThatDoesNotParse) {
  std::string text = ReadText(poses_file());
  const std::size_t line2 = text.find('\n') + 1;
  text.replace(line2, text.find(' ', line2) - line2, "1.0x");
  WriteText(poses_file(), text);
  ExpectOpenError({"poses/07.txt:2", "'1.0x' is not a number"});
}

TEST_F(TinyDataset, CountsThatDisagree) {
  fs::remove(scan(3));
  ExpectOpenError({"frame counts disagree", "velodyne files 3", "image_0 files 4"});
  ASSERT_TRUE(WriteScan(scan(3), SmallScan(3)).ok());
  WriteText(dir() / "times.txt", ReadText(dir() / "times.txt") + "0.5\n");
  ExpectOpenError({"frame counts disagree", "times.txt times 5"});
  ASSERT_TRUE(WriteTimes(dir() / "times.txt", {0.0, 0.1, 0.2, 0.3}).ok());
  WriteText(poses_file(), ReadText(poses_file()) + "1 0 0 0 0 1 0 0 0 0 1 9\n");
  ExpectOpenError({"frame counts disagree", "poses/07.txt poses 5"});
}

TEST_F(TinyDataset, LabelCountThatDisagrees) {
  fs::create_directories(dir() / "labels_0");
  for (int i = 0; i < kFrames - 1; ++i) {
    ASSERT_TRUE(cv::imwrite((dir() / "labels_0" / (FrameFileStem(i) + ".png")).string(),
                            cv::Mat(24, 32, CV_8UC1, cv::Scalar(7))));
  }
  ExpectOpenError({"frame counts disagree", "labels_0 files 3"});
}

TEST_F(TinyDataset, FrameNamesWithAGap) {
  fs::rename(image(3), dir() / "image_0/000004.png");
  ExpectOpenError({"image_0/000004.png", "should be 000003.png"});
}

TEST_F(TinyDataset, ImageThatDoesNotDecode) {
  WriteText(image(2), "\x89PNG but then garbage");
  const StatusOr<KittiSequence> sequence = Open();
  ASSERT_TRUE(sequence.ok()) << sequence.message();
  ASSERT_TRUE(sequence->LoadImage(1).ok());
  const StatusOr<cv::Mat> loaded = sequence->LoadImage(2);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(Contains(loaded.message(), "image_0/000002.png")) << loaded.message();
  EXPECT_TRUE(Contains(loaded.message(), "frame 2: does not decode")) << loaded.message();
  WriteText(image(0), "not an image at all");
  ExpectOpenError({"image_0/000000.png", "PNG"});
}

TEST_F(TinyDataset, ImageOfAnotherSizeThanFrame0) {
  ASSERT_TRUE(cv::imwrite(image(3).string(), GreyImage(40, 24)));
  const StatusOr<KittiSequence> sequence = Open();
  ASSERT_TRUE(sequence.ok()) << sequence.message();
  EXPECT_EQ(sequence->image_cols(), 32);
  const StatusOr<cv::Mat> loaded = sequence->LoadImage(3);
  ASSERT_FALSE(loaded.ok());
  EXPECT_TRUE(Contains(loaded.message(), "image_0/000003.png")) << loaded.message();
  EXPECT_TRUE(Contains(loaded.message(), "40x24 differs from frame 0's 32x24")) << loaded.message();
  const StatusOr<cv::Mat> out_of_range = sequence->LoadImage(kFrames);
  ASSERT_FALSE(out_of_range.ok());
  EXPECT_TRUE(Contains(out_of_range.message(), "frame 4 out of range")) << out_of_range.message();
}

TEST_F(TinyDataset, ImageThatIsNotEightBitGrey) {
  ASSERT_TRUE(cv::imwrite(image(1).string(), cv::Mat(24, 32, CV_8UC3, cv::Scalar(1, 2, 3))));
  const StatusOr<KittiSequence> sequence = Open();
  ASSERT_TRUE(sequence.ok()) << sequence.message();
  const StatusOr<cv::Mat> loaded = sequence->LoadImage(1);
  ASSERT_FALSE(loaded.ok()) << "no silent colour-to-grey conversion";
  EXPECT_TRUE(Contains(loaded.message(), "image_0/000001.png")) << loaded.message();
  EXPECT_TRUE(Contains(loaded.message(), "pixel type")) << loaded.message();
}

TEST_F(TinyDataset, EmptySequenceIsAnError) {
  fs::remove_all(dir() / "image_0");
  fs::remove_all(dir() / "velodyne");
  fs::create_directories(dir() / "image_0");
  fs::create_directories(dir() / "velodyne");
  WriteText(dir() / "times.txt", "");
  fs::remove(poses_file());
  ExpectOpenError({"sequences/07", "no frames"});
}

TEST_F(TinyDataset, CalibrationDefectsNameTheLine) {
  const fs::path calib = dir() / "calib.txt";
  const std::string good = ReadText(calib);
  const std::size_t tr = good.find("Tr:");
  WriteText(calib, good.substr(0, tr));
  ExpectOpenError({"calib.txt", "missing key 'Tr'"});
  WriteText(calib, good + "Tr_imu: 1 2 3\n");
  ExpectOpenError({"calib.txt:6", "unknown key 'Tr_imu'"});
  WriteText(calib, good.substr(0, tr) + "Tr: 1 0 0 0 0 1 0 0 0 0 1\n");
  ExpectOpenError({"calib.txt:5", "Tr needs 12 numbers, found 11"});
  WriteText(calib, good.substr(0, tr) + "Tr: 2 0 0 0 0 1 0 0 0 0 1 0\n");
  ExpectOpenError({"calib.txt", "not a rotation"});
  WriteText(calib, good + "R0_rect: 1 0 0 0 1 0 0 0 1\n");
  EXPECT_TRUE(Open().ok()) << "an R0_rect line is accepted";
}

TEST_F(TinyDataset, TimesDefectsNameTheLine) {
  WriteText(dir() / "times.txt", "0.0\n0.1\nnan\n0.3\n");
  ExpectOpenError({"times.txt:3", "not"});
  WriteText(dir() / "times.txt", "0.0\n0.1\n0.05\n0.3\n");
  ExpectOpenError({"times.txt:3", "backwards"});
  WriteText(dir() / "times.txt", "0.0\n0.1\n0.2 0.25\n0.3\n");
  ExpectOpenError({"times.txt:3", "expected 1 number, found 2"});
}

// ------------------------------------------------------------------------------------------------
// Writers and round trips.

Eigen::Isometry3d RandomPose(Rng& rng) {
  Eigen::Quaterniond q(rng.Normal(), rng.Normal(), rng.Normal(), rng.Normal());
  q.normalize();
  Eigen::Isometry3d pose(q);
  pose.translation() = 1000.0 * Eigen::Vector3d(rng.Normal(), rng.Normal(), rng.Normal());
  return pose;
}

bool BitIdentical(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  for (int i = 0; i < 16; ++i) {
    if (std::bit_cast<std::uint64_t>(a.matrix()(i)) != std::bit_cast<std::uint64_t>(b.matrix()(i))) {
      return false;
    }
  }
  return true;
}

TEST(KittiPoses, WriteReadRoundTripIsBitExact) {
  TempDir temp;
  Rng rng(2024);
  Trajectory poses;
  for (int i = 0; i < 500; ++i) poses.push_back(RandomPose(rng));
  poses[7].translation() = Eigen::Vector3d(1.0 / 3.0, -0.0, 5e-324);  // 1/3, negative zero, denormal
  poses[8].translation() = Eigen::Vector3d(1e300, -1e-300, 0.1);
  const fs::path file = temp.path() / "sub/dir/poses.txt";  // parents are created
  ASSERT_TRUE(WritePoses(file, poses).ok());
  const StatusOr<Trajectory> read = ReadPoses(file);
  ASSERT_TRUE(read.ok()) << read.message();
  ASSERT_EQ(read->size(), poses.size());
  for (std::size_t i = 0; i < poses.size(); ++i) EXPECT_TRUE(BitIdentical((*read)[i], poses[i])) << i;

  const std::string text = ReadText(file);
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 500);
  EXPECT_EQ(text.back(), '\n');
  for (const auto& entry : fs::directory_iterator(file.parent_path())) {
    EXPECT_EQ(entry.path().filename(), "poses.txt") << "no temporary file left behind";
  }
}

TEST(KittiPoses, ToleratesAMissingFinalNewlineAndTrailingBlankLinesOnly) {
  TempDir temp;
  const fs::path file = temp.path() / "poses.txt";
  const std::string line = "1 0 0 0.5 0 1 0 0 0 0 1 2.5";
  WriteText(file, line + "\n" + line);
  StatusOr<Trajectory> poses = ReadPoses(file);
  ASSERT_TRUE(poses.ok()) << poses.message();
  EXPECT_EQ(poses->size(), 2u);
  EXPECT_EQ((*poses)[1].translation().z(), 2.5);
  WriteText(file, line + "\r\n" + line + "\r\n\n  \n");
  poses = ReadPoses(file);
  ASSERT_TRUE(poses.ok()) << poses.message();
  EXPECT_EQ(poses->size(), 2u);
  WriteText(file, line + "\n\n" + line + "\n");
  poses = ReadPoses(file);
  ASSERT_FALSE(poses.ok()) << "a blank line inside would shift every later frame";
  EXPECT_TRUE(Contains(poses.message(), "poses.txt:2")) << poses.message();
  WriteText(file, line + "\n" + "1 0 0 0 0 1 0 0 0 0 1 inf\n");
  poses = ReadPoses(file);
  ASSERT_FALSE(poses.ok());
  EXPECT_TRUE(Contains(poses.message(), "poses.txt:2")) << poses.message();
  EXPECT_FALSE(ReadPoses(temp.path() / "absent.txt").ok());
}

TEST(KittiWriters, CalibrationTimesAndScansRoundTripExactly) {
  TempDir temp;
  const StatusOr<KittiCalibration> calib = ReadCalibration(kFixtureRoot / "sequences/00/calib.txt");
  ASSERT_TRUE(calib.ok()) << calib.message();
  ASSERT_TRUE(WriteCalibration(temp.path() / "calib.txt", *calib).ok());
  const StatusOr<KittiCalibration> calib_back = ReadCalibration(temp.path() / "calib.txt");
  ASSERT_TRUE(calib_back.ok()) << calib_back.message();
  for (int c = 0; c < 4; ++c) EXPECT_EQ(calib_back->P[c], calib->P[c]);
  EXPECT_EQ(calib_back->T_cam0_velo.matrix(), calib->T_cam0_velo.matrix());

  const std::vector<double> times = {0.0, 0.1037359, 1.0 / 3.0, 1234.5678901234567};
  ASSERT_TRUE(WriteTimes(temp.path() / "times.txt", times).ok());
  const StatusOr<std::vector<double>> times_back = ReadTimes(temp.path() / "times.txt");
  ASSERT_TRUE(times_back.ok()) << times_back.message();
  EXPECT_EQ(*times_back, times);

  const LidarScan scan = {{1.5f, -2.25f, 0.125f, 0.5f}, {-80.0f, 1e-7f, 3.0f, 1.0f}};
  ASSERT_TRUE(WriteScan(temp.path() / "scan.bin", scan).ok());
  EXPECT_EQ(fs::file_size(temp.path() / "scan.bin"), 32u);
  const StatusOr<LidarScan> scan_back = ReadScan(temp.path() / "scan.bin");
  ASSERT_TRUE(scan_back.ok()) << scan_back.message();
  ASSERT_EQ(scan_back->size(), 2u);
  EXPECT_EQ((*scan_back)[1].x, -80.0f);
  EXPECT_EQ((*scan_back)[1].y, 1e-7f);
  EXPECT_EQ((*scan_back)[0].reflectance, 0.5f);
}

}  // namespace
}  // namespace galimo
