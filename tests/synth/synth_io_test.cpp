// Generated sequences on disk: the KITTI reader loads them unchanged, same seed gives the same
// bytes, and `galimo synth` rejects bad options with the documented exit codes.

#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <map>
#include <string>
#include <thread>

#include <gtest/gtest.h>
#include <opencv2/imgcodecs.hpp>

#include "common/kitti/kitti_dataset.hpp"
#include "synth/io/synth_writer.hpp"

namespace galimo::synth {
namespace {
namespace fs = std::filesystem;

fs::path TempRoot(const std::string& name) {
  const fs::path root = fs::temp_directory_path() / ("galimo-synth-test-" + std::to_string(::getpid())) / name;
  fs::remove_all(root);
  return root;
}

std::string ReadBytes(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
}

StatusOr<WriteSummary> Write(const fs::path& root, std::uint64_t seed, int frames, int threads) {
  SynthOptions options;
  options.frames = frames;
  options.seed = seed;
  const SequenceGenerator generator(options);
  WriteOptions write;
  write.root = root;
  write.threads = threads;
  write.sequence = "04";
  write.corner_samples = 0;
  return WriteSequence(generator, write);
}

// Every file of a dataset root, as (relative path, bytes).
std::map<std::string, std::string> Files(const fs::path& root) {
  std::map<std::string, std::string> files;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (entry.is_regular_file()) files[fs::relative(entry.path(), root).string()] = ReadBytes(entry.path());
  }
  return files;
}

class WrittenSequence : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(TempRoot("a"));
    const auto summary = Write(*root_, 5, 3, 2);
    ASSERT_TRUE(summary.ok()) << summary.message();
    EXPECT_EQ(summary->frames, 3);
  }
  static void TearDownTestSuite() {
    fs::remove_all(root_->parent_path());
    delete root_;
  }
  static fs::path* root_;
};

fs::path* WrittenSequence::root_ = nullptr;

TEST_F(WrittenSequence, KittiReaderLoadsItUnchanged) {
  const auto seq = KittiSequence::Open(*root_, "04");
  ASSERT_TRUE(seq.ok()) << seq.message();
  EXPECT_EQ(seq->num_frames(), 3);
  ASSERT_TRUE(seq->has_ground_truth());
  ASSERT_TRUE(seq->has_labels());
  EXPECT_TRUE(seq->ground_truth()[0].matrix().isApprox(Eigen::Matrix4d::Identity(), 1e-15));
  EXPECT_GT(seq->ground_truth()[2].translation().z(), 1.5);  // drove forward (camera z)
  const auto fixture = ReadCalibration(std::string(GALIMO_FIXTURES_DIR) + "/kitti/seq00_first5/sequences/00/calib.txt");
  ASSERT_TRUE(fixture.ok()) << fixture.message();
  for (int k = 0; k < 4; ++k) EXPECT_TRUE(seq->calibration().P[k].isApprox(fixture->P[k], 1e-9)) << "P" << k;
  EXPECT_TRUE(seq->calibration().T_cam0_velo.matrix().isApprox(fixture->T_cam0_velo.matrix(), 1e-9));
  const double dt = seq->times()[1] - seq->times()[0];
  EXPECT_NEAR(dt, 0.1037, 0.001);
  const auto image = seq->LoadImage(2);
  ASSERT_TRUE(image.ok()) << image.message();
  EXPECT_EQ(image->cols, 1241);
  EXPECT_EQ(image->rows, 376);
  const auto labels = seq->LoadLabels(2);
  ASSERT_TRUE(labels.ok()) << labels.message();
  const auto scan = seq->LoadScan(2);
  ASSERT_TRUE(scan.ok()) << scan.message();
  EXPECT_GT(scan->size(), 100000u);
  const cv::Mat depth = cv::imread((*root_ / "sequences/04/depth_0/000002.png").string(), cv::IMREAD_UNCHANGED);
  EXPECT_EQ(depth.type(), CV_16UC1);
  EXPECT_EQ(depth.cols, 1241);
}

TEST_F(WrittenSequence, LeavesNoTemporaryFilesBehind) {
  for (const auto& entry : fs::recursive_directory_iterator(*root_)) {
    EXPECT_EQ(entry.path().filename().string().find(".partial"), std::string::npos) << entry.path();
  }
}

TEST_F(WrittenSequence, SameSeedGivesTheSameBytesWhateverTheThreadCount) {
  const fs::path again = TempRoot("b");
  ASSERT_TRUE(Write(again, 5, 3, 1).ok());
  const auto a = Files(*root_), b = Files(again);
  EXPECT_EQ(a.size(), 3u * 4u + 3u);  // 4 files per frame + calib, times, poses
  ASSERT_EQ(a.size(), b.size());
  for (const auto& [name, bytes] : a) EXPECT_TRUE(b.count(name) && b.at(name) == bytes) << name;
  const fs::path other = TempRoot("c");
  ASSERT_TRUE(Write(other, 6, 2, 2).ok());
  const auto c = Files(other);
  EXPECT_NE(c.at("sequences/04/image_0/000000.png"), a.at("sequences/04/image_0/000000.png"));
  EXPECT_NE(c.at("sequences/04/velodyne/000001.bin"), a.at("sequences/04/velodyne/000001.bin"));
}

// Temporary files and directories (".NN.partial-<pid>") anywhere under root.
// Entries named .NN.partial-<pid> below root (0 when root does not exist). Safe while a run
// writes or removes them: an entry gone mid-walk ends the walk instead of throwing.
int CountPartials(const fs::path& root) {
  int count = 0;
  std::error_code ec;
  for (fs::recursive_directory_iterator it(root, ec), end; !ec && it != end; it.increment(ec)) {
    count += it->path().filename().string().find(".partial-") != std::string::npos;
  }
  return count;
}

int RunGalimo(const std::string& args) {
  const std::string command = std::string(GALIMO_BINARY) + " " + args + " >/dev/null 2>&1";
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

TEST(SynthCommand, BadOptionsAreUsageErrorsAndUnwritableOutputIsAFailure) {
  const fs::path root = TempRoot("cli");
  EXPECT_EQ(RunGalimo("synth --scenario downtown --out " + root.string()), 2);
  EXPECT_EQ(RunGalimo("synth --scenario urban --frames 1 --out " + root.string()), 2);
  EXPECT_EQ(RunGalimo("synth --scenario urban --frames 2 --lidar-skew maybe --out " + root.string()), 2);
  EXPECT_EQ(RunGalimo("synth --scenario urban --frames 2"), 2);  // --out missing
  fs::create_directories(root);
  std::ofstream(root / "file") << "x";
  EXPECT_EQ(RunGalimo("synth --scenario urban --frames 2 --out " + (root / "file" / "sub").string()), 1);
  EXPECT_FALSE(fs::exists(root / "file" / "sub"));
  EXPECT_EQ(RunGalimo("bench synth --frames 1"), 2);
  fs::remove_all(root.parent_path());
}

TEST(SynthCommand, AnInterruptedRunLeavesNoSequenceThatLooksComplete) {
  const fs::path root = TempRoot("killed");
  // SIGKILL after 3 s, long before 300 frames are done (about 11 frames/s here).
  const int status = std::system(("timeout -s KILL 3 " + std::string(GALIMO_BINARY) +
                                  " synth --frames 300 --sequence 04 --out " + root.string() + " >/dev/null 2>&1").c_str());
  EXPECT_FALSE(WIFEXITED(status) && WEXITSTATUS(status) == 0);
  EXPECT_FALSE(fs::exists(root / "sequences" / "04"));
  EXPECT_FALSE(KittiSequence::Open(root, "04").ok());
  // A killed run cannot clean up; the next run in the same root removes what it left.
  EXPECT_GT(CountPartials(root), 0);
  EXPECT_EQ(RunGalimo("synth --frames 2 --sequence 05 --out " + root.string()), 0);
  EXPECT_EQ(CountPartials(root), 0);
  EXPECT_TRUE(KittiSequence::Open(root, "05").ok());
  fs::remove_all(root.parent_path());
}

// SIGTERM once the run is writing frames (its partial directory exists; a fixed delay raced the
// start-up on a loaded machine, where the signal could come before the handler was installed).
TEST(SynthCommand, SigtermStopsTheRunWhichRemovesItsTemporaryFiles) {
  const fs::path root = TempRoot("terminated");
  const pid_t pid = ::fork();
  ASSERT_GE(pid, 0);
  if (pid == 0) {
    const std::string out = root.string();
    std::freopen("/dev/null", "w", stdout);
    std::freopen("/dev/null", "w", stderr);
    ::execl(GALIMO_BINARY, GALIMO_BINARY, "synth", "--frames", "300", "--sequence", "04", "--out",
            out.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  bool writing = false;
  for (int i = 0; i < 1200 && !writing; ++i) {  // up to 60 s
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    writing = CountPartials(root) > 0;
  }
  EXPECT_TRUE(writing) << "the run never started writing";
  ::kill(pid, SIGTERM);
  int status = 0;
  ASSERT_EQ(::waitpid(pid, &status, 0), pid);
  ASSERT_TRUE(WIFEXITED(status)) << "killed by signal " << (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
  EXPECT_EQ(WEXITSTATUS(status), 128 + SIGTERM);
  EXPECT_FALSE(fs::exists(root / "sequences" / "04"));
  EXPECT_EQ(CountPartials(root), 0);
  fs::remove_all(root.parent_path());
}

}  // namespace
}  // namespace galimo::synth
