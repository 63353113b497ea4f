// `galimo metric`: the KITTI devkit metric and APE of estimated trajectories against ground truth.

#include <cstdio>
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "common/metrics/odometry_metrics.hpp"

namespace galimo::cli {
namespace {

struct MetricOptions {
  std::vector<std::string> gt_files;
  std::vector<std::string> est_files;
  Alignment align = Alignment::kSe3;
  bool json = false;
};

// One --gt/--est pair with its own metric (the pooled metric is computed over all pairs).
struct SequenceResult {
  std::string gt_file;
  std::string est_file;
  Trajectory ground_truth;
  Trajectory estimate;
  KittiErrors errors;
  double ape_rmse_m = 0.0;
};

nlohmann::json OptionalJson(const std::optional<double>& value) {
  return value ? nlohmann::json(*value) : nlohmann::json(nullptr);
}

// Every devkit length appears, with n = 0 and null errors where it has no segment.
nlohmann::json PerLengthJson(const KittiErrors& errors) {
  nlohmann::json out = nlohmann::json::object();
  for (const double length_m : kKittiSegmentLengthsM) {
    out[std::to_string(int(length_m))] = {{"n", 0}, {"t_err_pct", nullptr},
                                          {"r_err_deg_per_m", nullptr}};
  }
  for (const LengthErrors& l : errors.per_length) {
    out[std::to_string(int(l.length_m))] = {
        {"n", l.segments}, {"t_err_pct", l.t_err_pct}, {"r_err_deg_per_m", l.r_err_deg_per_m}};
  }
  return out;
}

nlohmann::json ResultJson(const KittiErrors& pooled, double ape_rmse_m, Alignment alignment,
                          const std::vector<SequenceResult>& sequences) {
  nlohmann::json out;
  out["t_err_pct"] = OptionalJson(pooled.t_err_pct);
  out["r_err_deg_per_m"] = OptionalJson(pooled.r_err_deg_per_m);
  out["ape_rmse_m"] = ape_rmse_m;
  out["align"] = std::string(ToString(alignment));
  out["segments"] = pooled.segments;
  out["frames"] = pooled.frames;
  out["per_length"] = PerLengthJson(pooled);
  if (sequences.size() > 1) {
    out["sequences"] = nlohmann::json::array();
    for (const SequenceResult& s : sequences) {
      out["sequences"].push_back({{"gt", s.gt_file}, {"est", s.est_file},
                                  {"frames", s.errors.frames}, {"segments", s.errors.segments},
                                  {"t_err_pct", OptionalJson(s.errors.t_err_pct)},
                                  {"r_err_deg_per_m", OptionalJson(s.errors.r_err_deg_per_m)},
                                  {"ape_rmse_m", s.ape_rmse_m}});
    }
  }
  return out;
}

std::string Format(const std::optional<double>& value, const char* format) {
  if (!value) return "-";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), format, *value);
  return buffer;
}

void PrintTable(const KittiErrors& pooled, double ape_rmse_m, Alignment alignment,
                const std::vector<SequenceResult>& sequences) {
  std::printf("%-10s %8s %9s %11s %15s %12s\n", "", "frames", "segments", "t_err [%]",
              "r_err [deg/m]", "APE [m]");
  for (std::size_t i = 0; i < sequences.size() && sequences.size() > 1; ++i) {
    const SequenceResult& s = sequences[i];
    std::printf("%-10s %8d %9d %11s %15s %12.4f   %s\n", ("seq " + std::to_string(i)).c_str(),
                s.errors.frames, s.errors.segments, Format(s.errors.t_err_pct, "%.4f").c_str(),
                Format(s.errors.r_err_deg_per_m, "%.6f").c_str(), s.ape_rmse_m, s.est_file.c_str());
  }
  std::printf("%-10s %8d %9d %11s %15s %12.4f   (APE %s, %s)\n", "pooled", pooled.frames,
              pooled.segments, Format(pooled.t_err_pct, "%.4f").c_str(),
              Format(pooled.r_err_deg_per_m, "%.6f").c_str(), ape_rmse_m,
              std::string(ToString(alignment)).c_str(),
              sequences.size() > 1 ? "mean over sequences" : "one sequence");
  std::printf("\nper length   segments   t_err [%%]   r_err [deg/m]\n");
  for (const LengthErrors& l : pooled.per_length) {
    std::printf("%6.0f m %12d %11.4f %15.6f\n", l.length_m, l.segments, l.t_err_pct,
                l.r_err_deg_per_m);
  }
}

// Reads every file; the message of a failure names the file.
StatusOr<std::vector<SequenceResult>> ReadSequences(const MetricOptions& opt) {
  std::vector<SequenceResult> sequences(opt.gt_files.size());
  for (std::size_t i = 0; i < sequences.size(); ++i) {
    SequenceResult& s = sequences[i];
    s.gt_file = opt.gt_files[i];
    s.est_file = opt.est_files[i];
    StatusOr<Trajectory> gt = ReadPoses(s.gt_file);
    if (!gt.ok()) return gt.status();
    StatusOr<Trajectory> est = ReadPoses(s.est_file);
    if (!est.ok()) return est.status();
    s.ground_truth = std::move(*gt);
    s.estimate = std::move(*est);
  }
  return sequences;
}

// Per-sequence devkit errors and APE; the failure message names the pair's files.
Status EvaluateSequence(SequenceResult* s, Alignment alignment) {
  const std::string files = " (--gt " + s->gt_file + ", --est " + s->est_file + ")";
  StatusOr<KittiErrors> errors = ComputeKittiErrors(s->ground_truth, s->estimate);
  if (!errors.ok()) return Status::Error(errors.message() + files);
  StatusOr<double> ape = ComputeApeRmse(s->ground_truth, s->estimate, alignment);
  if (!ape.ok()) return Status::Error(ape.message() + files);
  s->errors = *errors;
  s->ape_rmse_m = *ape;
  return Status::Ok();
}

int RunMetric(const MetricOptions& opt) {
  const Alignment alignment = opt.align;
  if (opt.gt_files.size() != opt.est_files.size()) {
    return Fail("metric", "give one --est per --gt (got " + std::to_string(opt.gt_files.size()) +
                              " --gt and " + std::to_string(opt.est_files.size()) + " --est)",
                kExitUsage);
  }
  StatusOr<std::vector<SequenceResult>> sequences = ReadSequences(opt);
  if (!sequences.ok()) return Fail("metric", sequences.message());
  std::vector<TrajectoryPair> pairs;
  double ape_sum_m = 0.0;
  for (SequenceResult& s : *sequences) {
    if (Status status = EvaluateSequence(&s, alignment); !status.ok()) {
      return Fail("metric", status.message());
    }
    pairs.push_back({s.ground_truth, s.estimate});
    ape_sum_m += s.ape_rmse_m;
  }
  const StatusOr<KittiErrors> pooled = ComputeKittiErrors(pairs);
  if (!pooled.ok()) return Fail("metric", pooled.message());
  const double ape_rmse_m = ape_sum_m / static_cast<double>(sequences->size());
  if (opt.json) {
    PrintJson(ResultJson(*pooled, ape_rmse_m, alignment, *sequences));
  } else {
    PrintTable(*pooled, ape_rmse_m, alignment, *sequences);
  }
  return kExitOk;
}

}  // namespace

void AddMetricCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<MetricOptions>();
  CLI::App* cmd = app.add_subcommand(
      "metric", "KITTI devkit error (t_err %, r_err deg/m) and APE RMSE of estimated trajectories");
  cmd->add_option("--gt", opt->gt_files,
                  "ground-truth poses file (KITTI format: 12 numbers per line); repeat once per "
                  "sequence, in the same order as --est")
      ->required();
  cmd->add_option("--est", opt->est_files,
                  "estimated poses file, one pose per frame of the matching --gt")
      ->required();
  cmd->add_option("--align", opt->align,
                  "APE alignment of the estimate onto the ground truth: se3 (default, Umeyama "
                  "rotation + translation, as evo_ape -a), sim3 (with scale, evo_ape -a -s) or none")
      ->transform(EnumNames(kAlignmentNames));
  cmd->add_flag("--json", opt->json,
                "print JSON: t_err_pct, r_err_deg_per_m, ape_rmse_m, align, segments, frames, "
                "per_length {\"100\": {n, t_err_pct, r_err_deg_per_m}, ...} and, with several "
                "sequences, sequences [...]; errors are null where there is no segment");
  cmd->footer(
      "The devkit metric (lengths 100..800 m, a start every 10 frames, GT path distances in float)\n"
      "is the unweighted mean over all segments pooled over the given sequences; the devkit\n"
      "metric does not depend on --align. With several sequences ape_rmse_m is the mean of the\n"
      "per-sequence APE. Exit codes: 0 ok, 1 unreadable file or unequal pose counts, 2 usage.");
  cmd->callback([opt, &exit_code] { exit_code = RunMetric(*opt); });
}

}  // namespace galimo::cli
