// `galimo evaluate`: run the LIMO pipeline on sequences with one parameter set and score it.


#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "common/kitti/kitti_dataset.hpp"
#include "common/params/limo_params.hpp"
#include "worker/limo/limo_evaluator.hpp"

namespace galimo::cli {
namespace {

struct EvaluateOptions {
  std::string dataset;
  std::vector<std::string> sequences;
  std::string values;
  std::string chromosome;
  Decoding decoding = Decoding::kScaled;
  PoseOutput output = PoseOutput::kOnline;
  std::string poses_out;
  std::string cache_dir = "frontend-cache";
  bool json = false;
};

// Stock parameters unless --values or --chromosome gives others.
StatusOr<LimoParams> ParamsFrom(const EvaluateOptions& opt) {
  if (!opt.values.empty() && !opt.chromosome.empty()) {
    return Status::Error("give at most one of --values and --chromosome");
  }
  if (!opt.values.empty()) {
    StatusOr<LimoParams> p = ParseValues(opt.values);
    if (!p.ok()) return Status::Error("--values: " + p.message());
    return p;
  }
  if (!opt.chromosome.empty()) {
    const StatusOr<Chromosome> c = Chromosome::Parse(opt.chromosome);
    if (!c.ok()) return Status::Error("--chromosome: " + c.message());
    return Decode(*c, opt.decoding);
  }
  return LimoParams{};
}

nlohmann::json ParamsJson(const LimoParams& params) {
  nlohmann::json out;
  for (const ParamSpec& spec : kParamTable) {
    const double v = spec.get(params);
    out[std::string(spec.name)] = spec.integer ? nlohmann::json(int(v)) : nlohmann::json(v);
  }
  return out;
}

nlohmann::json Optional(const std::optional<double>& v) {
  return v ? nlohmann::json(*v) : nlohmann::json(nullptr);
}

nlohmann::json SequenceJson(const std::string& name, const LimoEvaluation& e) {
  const EvaluationResult& r = e.result;
  nlohmann::json out;
  out["sequence"] = name;
  out["frames"] = r.frames;
  out["status"] = r.status == EvaluationStatus::kOk ? "ok" : "failed";
  out["message"] = r.message;
  out["t_err_pct"] = Optional(r.t_err_pct);
  out["r_err_deg_per_m"] = Optional(r.r_err_deg_per_m);
  out["ape_rmse_m"] = Optional(r.ape_rmse_m);
  out["segments"] = r.segments;
  out["keyframes"] = r.keyframes;
  out["prior_fallbacks"] = {
      {"essential", e.prior_kinds[static_cast<int>(PriorKind::kEssential)]},
      {"constant_velocity", e.prior_kinds[static_cast<int>(PriorKind::kConstantVelocity)]},
      {"total", r.prior_fallbacks}};
  out["frontend_s"] = r.frontend_s;
  out["backend_s"] = r.backend_s;
  out["backend_fps"] = e.backend_fps;
  return out;
}

void PrintTable(const nlohmann::json& doc) {
  std::printf("params  %s\n", doc["params_text"].get<std::string>().c_str());
  std::printf("%-4s %6s %-7s %9s %11s %9s %5s %6s %9s %9s %8s\n", "seq", "frames", "status",
              "t_err[%]", "r_err[d/m]", "APE[m]", "KFs", "fallb", "front[s]", "back[s]", "fps");
  for (const auto& s : doc["sequences"]) {
    auto num = [](const nlohmann::json& v, const char* fmt) {
      char b[32];
      if (v.is_null()) return std::string("-");
      std::snprintf(b, sizeof b, fmt, v.get<double>());
      return std::string(b);
    };
    std::printf("%-4s %6d %-7s %9s %11s %9s %5d %6d %9.2f %9.2f %8.1f\n",
                s["sequence"].get<std::string>().c_str(), s["frames"].get<int>(),
                s["status"].get<std::string>().c_str(), num(s["t_err_pct"], "%.3f").c_str(),
                num(s["r_err_deg_per_m"], "%.5f").c_str(), num(s["ape_rmse_m"], "%.3f").c_str(),
                s["keyframes"].get<int>(), s["prior_fallbacks"]["total"].get<int>(),
                s["frontend_s"].get<double>(), s["backend_s"].get<double>(),
                s["backend_fps"].get<double>());
    if (!s["message"].get<std::string>().empty()) {
      std::printf("     %s\n", s["message"].get<std::string>().c_str());
    }
  }
  std::printf("mean t_err %s %%, mean APE %s m, fitness %.6g\n",
              doc["mean_t_err_pct"].is_null() ? "-" : std::to_string(doc["mean_t_err_pct"].get<double>()).c_str(),
              doc["mean_ape_rmse_m"].is_null() ? "-" : std::to_string(doc["mean_ape_rmse_m"].get<double>()).c_str(),
              doc["fitness"].get<double>());
}

int RunEvaluate(const EvaluateOptions& opt) {
  const StatusOr<LimoParams> params = ParamsFrom(opt);
  if (!params.ok()) return Fail("evaluate", params.message(), kExitUsage);
  std::vector<std::string> names;
  for (const std::string& name : opt.sequences) {
    if (!name.empty()) names.push_back(name);
  }
  if (names.empty()) return Fail("evaluate", "--sequences names no sequence", kExitUsage);
  LimoEvaluatorOptions evaluator_options;
  evaluator_options.cache_dir = opt.cache_dir;
  evaluator_options.output = opt.output;
  LimoEvaluator evaluator(evaluator_options);
  nlohmann::json doc;
  doc["params"] = ParamsJson(*params);
  doc["params_text"] = FormatValues(*params);
  doc["output"] = NameOf(kPoseOutputNames, opt.output);
  doc["sequences"] = nlohmann::json::array();
  // Means over the sequences that define the error: a sequence with no 100 m segment has no KITTI
  // error (it still has an APE) and is not a failure; a failed sequence is.
  double t_sum = 0.0, ape_sum = 0.0;
  int t_count = 0, ape_count = 0;
  bool all_ok = true;
  for (const std::string& name : names) {
    const LimoEvaluation e = evaluator.EvaluateDetailed({"", opt.dataset, name, *params}, {});
    const bool ok = e.result.status == EvaluationStatus::kOk;
    all_ok = all_ok && ok;
    if (ok && e.result.t_err_pct) t_sum += *e.result.t_err_pct, ++t_count;
    if (ok && e.result.ape_rmse_m) ape_sum += *e.result.ape_rmse_m, ++ape_count;
    if (!opt.poses_out.empty() && !e.poses.empty()) {
      std::error_code ec;
      std::filesystem::create_directories(opt.poses_out, ec);
      const Status written = WritePoses(std::filesystem::path(opt.poses_out) / (name + ".txt"), e.poses);
      if (!written.ok()) return Fail("evaluate", written.message());
    }
    doc["sequences"].push_back(SequenceJson(name, e));
  }
  const auto mean = [&](double sum, int count) {
    return all_ok && count > 0 ? nlohmann::json(sum / count) : nlohmann::json(nullptr);
  };
  doc["mean_t_err_pct"] = mean(t_sum, t_count);
  doc["mean_ape_rmse_m"] = mean(ape_sum, ape_count);
  // The seed paper's fitness shape: 1 / mean error; a failed sequence makes it 0.
  doc["fitness"] = all_ok && t_sum > 0 ? t_count / t_sum : 0.0;
  if (opt.json) {
    PrintJson(doc);
  } else {
    PrintTable(doc);
  }
  return all_ok ? kExitOk : kExitFailure;
}

}  // namespace

void AddEvaluateCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<EvaluateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "evaluate",
      "Run the LIMO pipeline (frontend cache + backend) with one parameter set on KITTI-format "
      "sequences and score it against poses/NN.txt (KITTI devkit error and SE(3) APE)");
  cmd->add_option("--dataset", opt->dataset, "KITTI odometry root (sequences/NN/..., poses/NN.txt)")
      ->required();
  cmd->add_option("--sequences", opt->sequences, "comma-separated sequence names, e.g. 04,01")
      ->required()
      ->delimiter(',');
  cmd->add_option("--values", opt->values,
                  "the five parameters d,near,middle,far,mu (default stock 0.95,400,400,400,0.9)");
  cmd->add_option("--chromosome", opt->chromosome, "55 characters of 0/1, decoded with --decoding");
  cmd->add_option("--decoding", opt->decoding, "chromosome decoding: scaled (default) or reference")
      ->transform(EnumNames(kDecodingNames));
  cmd->add_option("--output", opt->output,
                  "scored trajectory: online (default; KFs as optimised when newest, other frames "
                  "their prior) or refined (final KF poses, frames re-chained)")
      ->transform(EnumNames(kPoseOutputNames));
  cmd->add_option("--poses-out", opt->poses_out, "write the scored poses as DIR/NN.txt (KITTI format)");
  cmd->add_option("--cache-dir", opt->cache_dir,
                  "frontend track cache directory (default frontend-cache; built when missing)");
  cmd->add_flag("--json", opt->json,
                "print JSON: params, sequences[] (frames, status, t_err_pct, r_err_deg_per_m, "
                "ape_rmse_m, keyframes, prior_fallbacks, frontend_s, backend_s, backend_fps), "
                "mean_t_err_pct, mean_ape_rmse_m, fitness");
  cmd->footer("Exit code 1 when any sequence fails (a diverged run is a failure, fitness 0). A sequence\n"
              "shorter than 100 m has no KITTI error and is left out of mean_t_err_pct; it is no failure.");
  cmd->callback([opt, &exit_code] { exit_code = RunEvaluate(*opt); });
}

}  // namespace galimo::cli
