// `galimo frontend`: build (or load) the frontend cache of one sequence and print statistics.


#include <chrono>
#include <cstdio>
#include <fstream>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <opencv2/core/utility.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "worker/limo/frontend.hpp"
#include "worker/frontend/frontend_stats.hpp"

namespace galimo::cli {
namespace {

struct FrontendCommandOptions {
  std::string dataset;
  std::string sequence;
  std::string cache_dir = "frontend-cache";
  std::string dump_csv;
  bool json = false;
};

nlohmann::json StatsJson(const FrontendStats& s, const FrontendLoad& load) {
  nlohmann::json out;
  out["frames"] = s.frames;
  out["tracks_per_frame"] = {{"mean", s.tracks_mean}, {"min", s.tracks_min}, {"max", s.tracks_max}};
  out["observations"] = s.observations;
  out["share_depth"] = {{"object", s.share_depth_object},
                        {"ground", s.share_depth_ground},
                        {"any", s.share_depth_object + s.share_depth_ground}};
  nlohmann::json histogram = nlohmann::json::object();
  for (const auto& [lower, n] : s.length_histogram) histogram[">=" + std::to_string(lower)] = n;
  out["track_length"] = {{"tracks", s.tracks}, {"mean", s.length_mean},
                         {"median", s.length_median}, {"max", s.length_max},
                         {"histogram", histogram}};
  nlohmann::json labels = nlohmann::json::object();
  for (const auto& [label, n] : s.label_counts) {
    labels[label == kNoLabel ? "none" : std::to_string(label)] = n;
  }
  out["label_counts"] = labels;
  out["has_labels"] = load.tracks.has_labels;
  out["seconds"] = load.seconds;
  out["frames_per_second"] = load.seconds > 0 ? s.frames / load.seconds : 0.0;
  out["from_cache"] = load.from_cache;
  return out;
}

void PrintStats(const nlohmann::json& j) {
  std::printf("frames              %d\n", j["frames"].get<int>());
  std::printf("tracks per frame    mean %.1f  min %d  max %d  (frames 1..)\n",
              j["tracks_per_frame"]["mean"].get<double>(), j["tracks_per_frame"]["min"].get<int>(),
              j["tracks_per_frame"]["max"].get<int>());
  std::printf("with depth          %.1f %%  (object plane %.1f %%, ground %.1f %%)\n",
              100 * j["share_depth"]["any"].get<double>(), 100 * j["share_depth"]["object"].get<double>(),
              100 * j["share_depth"]["ground"].get<double>());
  const auto& length = j["track_length"];
  std::printf("track length        %lld tracks, mean %.2f, median %d, max %d\n",
              length["tracks"].get<long long>(), length["mean"].get<double>(),
              length["median"].get<int>(), length["max"].get<int>());
  std::printf("  histogram        ");
  for (const auto& [bucket, n] : length["histogram"].items()) std::printf(" %s: %lld", bucket.c_str(), n.get<long long>());
  std::printf("\nlabel counts       ");
  for (const auto& [label, n] : j["label_counts"].items()) std::printf(" %s: %lld", label.c_str(), n.get<long long>());
  std::printf("\nseconds             %.3f  (%.1f frames/s)\nfrom cache          %s\n",
              j["seconds"].get<double>(), j["frames_per_second"].get<double>(),
              j["from_cache"].get<bool>() ? "yes" : "no");
}

Status DumpCsv(const std::string& file, const FrontendSequence& tracks) {
  std::ofstream out(file);
  if (!out) return Status::Error(file + ": cannot create");
  out << "frame,track_id,u,v,depth_m,depth_kind,label\n";
  static constexpr const char* kKind[] = {"none", "object", "ground"};
  char line[160];
  for (std::size_t k = 0; k < tracks.frames.size(); ++k) {
    for (const TrackObservation& o : tracks.frames[k].observations) {
      char depth[32] = "";
      if (o.depth_kind != DepthKind::kNone) std::snprintf(depth, sizeof(depth), "%.4f", o.depth_m);
      char label[8] = "";
      if (o.label != kNoLabel) std::snprintf(label, sizeof(label), "%d", o.label);
      std::snprintf(line, sizeof(line), "%zu,%llu,%.3f,%.3f,%s,%s,%s\n", k,
                    static_cast<unsigned long long>(o.track_id), o.u, o.v, depth,
                    kKind[static_cast<int>(o.depth_kind)], label);
      out << line;
    }
  }
  out.flush();
  if (!out) return Status::Error(file + ": write failed");
  return Status::Ok();
}

int RunFrontendCommand(const FrontendCommandOptions& opt) {
  cv::setNumThreads(1);  // the result does not depend on it; one core per worker process
  StatusOr<KittiSequence> sequence = KittiSequence::Open(opt.dataset, opt.sequence);
  if (!sequence.ok()) return Fail("frontend", sequence.message());
  StatusOr<FrontendLoad> load = LoadOrBuildFrontend(*sequence, FrontendOptions{}, opt.cache_dir);
  if (!load.ok()) return Fail("frontend", load.message());
  if (!opt.dump_csv.empty()) {
    if (Status s = DumpCsv(opt.dump_csv, load->tracks); !s.ok()) return Fail("frontend", s.message());
  }
  const nlohmann::json stats = StatsJson(ComputeFrontendStats(load->tracks), *load);
  if (opt.json) {
    PrintJson(stats);
  } else {
    PrintStats(stats);
  }
  return kExitOk;
}

}  // namespace

void AddFrontendCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<FrontendCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "frontend",
      "Run the LIMO frontend (feature tracks, semantic labels, LIDAR depth) over one sequence, "
      "or load its cache, and print statistics");
  cmd->add_option("--dataset", opt->dataset, "KITTI odometry dataset root (holds sequences/NN/)")
      ->required();
  cmd->add_option("--sequence", opt->sequence, "sequence name, e.g. 00")->required();
  cmd->add_option("--cache-dir", opt->cache_dir,
                  "directory of the track cache files (created; a stale or corrupt cache is "
                  "rebuilt)")
      ->capture_default_str();
  cmd->add_option("--dump-csv", opt->dump_csv,
                  "also write every observation as CSV: frame,track_id,u,v,depth_m,depth_kind,"
                  "label (depth_m and label empty when none)");
  cmd->add_flag("--json", opt->json,
                "print JSON (frames, tracks_per_frame, share_depth, track_length, label_counts, "
                "seconds, frames_per_second, from_cache)");
  cmd->callback([opt, &exit_code] { exit_code = RunFrontendCommand(*opt); });
}

}  // namespace galimo::cli
