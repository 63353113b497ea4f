// `galimo bench metric`: how long the KITTI devkit metric and the APE take on a real sequence.

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "common/metrics/odometry_metrics.hpp"
#include "common/random.hpp"

namespace galimo::cli {
namespace {

struct MetricBenchOptions {
  std::string gt_file = "../shared/fixtures/kitti/gt_poses/00.txt";
  int repeat = 20;
  bool json = false;
};

// A plausible odometry estimate: the GT's frame-to-frame motions with 1 % too much translation and
// a little seeded rotation noise, chained up again (so errors grow along the path as real drift).
Trajectory PerturbedCopy(const Trajectory& ground_truth, std::uint64_t seed) {
  Rng rng(seed);
  Trajectory estimate(ground_truth.size());
  if (ground_truth.empty()) return estimate;
  estimate[0] = ground_truth[0];
  for (std::size_t i = 1; i < ground_truth.size(); ++i) {
    Eigen::Isometry3d motion = ground_truth[i - 1].inverse() * ground_truth[i];
    motion.translation() *= 1.01;
    const Eigen::Vector3d axis(rng.Normal(), rng.Normal(), rng.Normal());
    motion.linear() = motion.linear() * Eigen::AngleAxisd(1e-4 * axis.norm(), axis.normalized())
                                            .toRotationMatrix();
    estimate[i] = estimate[i - 1] * motion;
  }
  return estimate;
}

struct Timing {
  double min_ms = 0.0;
  double median_ms = 0.0;
};

template <class Fn>
Timing TimeRepeated(int repeat, Fn&& fn) {
  std::vector<double> ms;
  for (int i = 0; i < repeat; ++i) {
    const auto start = std::chrono::steady_clock::now();
    fn();
    const auto stop = std::chrono::steady_clock::now();
    ms.push_back(std::chrono::duration<double, std::milli>(stop - start).count());
  }
  std::sort(ms.begin(), ms.end());
  return {ms.front(), ms[ms.size() / 2]};
}

int RunMetricBench(const MetricBenchOptions& opt) {
  if (opt.repeat < 1) return Fail("bench metric", "--repeat must be at least 1", kExitUsage);
  const StatusOr<Trajectory> gt = ReadPoses(opt.gt_file);
  if (!gt.ok()) return Fail("bench metric", gt.message());
  const Trajectory estimate = PerturbedCopy(*gt, 42);
  StatusOr<KittiErrors> errors = ComputeKittiErrors(*gt, estimate);
  StatusOr<double> ape = ComputeApeRmse(*gt, estimate, Alignment::kSe3);
  if (!errors.ok()) return Fail("bench metric", errors.message());
  if (!ape.ok()) return Fail("bench metric", ape.message());
  const Timing kitti = TimeRepeated(opt.repeat, [&] { errors = ComputeKittiErrors(*gt, estimate); });
  const Timing se3 = TimeRepeated(opt.repeat, [&] { ape = ComputeApeRmse(*gt, estimate); });
  if (opt.json) {
    PrintJson({{"gt", opt.gt_file}, {"poses", gt->size()}, {"repeat", opt.repeat},
               {"segments", errors->segments}, {"kitti_min_ms", kitti.min_ms},
               {"kitti_median_ms", kitti.median_ms}, {"ape_se3_min_ms", se3.min_ms},
               {"ape_se3_median_ms", se3.median_ms}});
    return kExitOk;
  }
  std::printf("%s: %zu poses, %d segments, %d repeats\n", opt.gt_file.c_str(), gt->size(),
              errors->segments, opt.repeat);
  std::printf("  devkit metric   min %.3f ms  median %.3f ms\n", kitti.min_ms, kitti.median_ms);
  std::printf("  APE (SE(3))     min %.3f ms  median %.3f ms\n", se3.min_ms, se3.median_ms);
  return kExitOk;
}

}  // namespace

void AddMetricBench(CLI::App& bench, int& exit_code) {
  auto opt = std::make_shared<MetricBenchOptions>();
  CLI::App* cmd = bench.add_subcommand(
      "metric", "Time the KITTI devkit metric and the SE(3) APE on a ground truth vs a perturbed "
                "copy of it (1 % scale error + seeded rotation noise per frame)");
  cmd->add_option("--gt", opt->gt_file,
                  "ground-truth poses file; the default, ../shared/fixtures/kitti/gt_poses/00.txt, "
                  "is relative to the CURRENT directory (it fits when run from /work/main)")
      ->capture_default_str();
  cmd->add_option("--repeat", opt->repeat, "timed runs of each metric (min and median reported)")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json,
                "print JSON: gt, poses, repeat, segments, kitti_min_ms, kitti_median_ms, "
                "ape_se3_min_ms, ape_se3_median_ms");
  cmd->callback([opt, &exit_code] { exit_code = RunMetricBench(*opt); });
}

}  // namespace galimo::cli
