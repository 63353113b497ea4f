#pragma once
// The datasets a worker offers, as its hello announces them (glue: reads the KITTI tree).
//
//   NAME=DIR                         a KITTI odometry root: every DIR/sequences/NN that opens
//                                    (KittiSequence::Open), with its fingerprint and frame count
//   NAME=virtual:SEQ=FRAMES[,...]    no files: named sequences with frame counts, fingerprinted
//                                    from the text; for the analytic evaluator (tests, benchmarks)

#include <string>
#include <vector>

#include "common/status.hpp"

namespace galimo {

struct WorkerSequence {
  std::string name;
  std::string fingerprint;
  int frames = 0;
};

struct WorkerDataset {
  std::string name;
  std::string root;             // "" for a virtual dataset
  bool is_virtual = false;
  std::vector<WorkerSequence> sequences;
  const WorkerSequence* Find(const std::string& sequence) const;
};

// Parses one --dataset argument; the message names the argument and the sequence at fault.
StatusOr<WorkerDataset> LoadWorkerDataset(const std::string& argument);

}  // namespace galimo
