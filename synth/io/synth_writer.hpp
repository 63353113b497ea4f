#pragma once
// Writing a generated sequence in the KITTI odometry layout (glue: files).
//
// root/sequences/NN/{image_0,velodyne,labels_0,depth_0}/%06d.*, calib.txt, times.txt and
// root/poses/NN.txt. Everything is first written under hidden temporary names next to the
// targets (root/sequences/.NN.partial-<pid>, root/poses/.NN.txt.partial-<pid>) and renamed at the
// end, poses first: an interrupted run leaves no sequences/NN that looks complete. A run that is
// asked to stop (WriteOptions::stop_requested) removes its temporary files; one that was killed
// leaves them, and the next run in the same root removes them once their process is gone.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "common/status.hpp"
#include "synth/synth_sequence.hpp"

namespace galimo::synth {

struct WriteOptions {
  std::filesystem::path root;   // dataset root (created if missing)
  std::string sequence = "00";  // two digits or any name without '/'
  int corner_samples = 10;      // frames (evenly spread) whose Shi-Tomasi corners are counted, >= 0
  int threads = 2;              // frames rendered and written at once, [1, 64]; the files do not
                                // depend on it
  std::function<void(int done, int total)> progress;  // called after each frame (from any of the
                                                      // threads, one call at a time), may be empty
  std::function<bool()> stop_requested;  // polled before each frame (from any thread), may be
                                         // empty; true stops the run with an error
};

struct WriteSummary {
  int frames = 0;
  double points_mean = 0.0;  // points per scan
  int points_min = 0;
  int points_max = 0;
  std::vector<int> corner_frames;  // sampled frames and their corner counts
  std::vector<int> corners;
  double seconds = 0.0;      // wall time of rendering and writing
};

// Writes every frame of `generator`; I/O errors name the file. First removes the temporary files
// that killed runs left in root (those whose process id is no longer alive).
StatusOr<WriteSummary> WriteSequence(const SequenceGenerator& generator, const WriteOptions& options);

// Shi-Tomasi corners as LIMO's frontend would find them: cv::goodFeaturesToTrack with quality
// level 0.01 and minimum distance 5 px, no cap on the count.
int CountCorners(const CameraFrame& frame);

// CPU time (user + system, all threads) this process has used so far [s].
double ProcessCpuSeconds();

}  // namespace galimo::synth
