// `galimo report JOB --out DIR`: the tuning report of a job from the coordinator's stored
// results (no dataset needed): index.html, figures as SVG and PDF, their data as CSV
// (cli/report/report_writer.hpp).

#include <chrono>
#include <filesystem>
#include <iostream>
#include <memory>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "cli/control_client.hpp"
#include "cli/report/report_writer.hpp"
#include "cli/report_source.hpp"
#include "common/kitti/kitti_dataset.hpp"

namespace galimo::cli {
namespace {

using nlohmann::json;

struct ReportCommandOptions {
  ControlTarget target;
  std::string job;
  std::string out;
  bool json = false;
  report::RenderOptions render;
};

std::uintmax_t DirectoryBytes(const std::filesystem::path& dir) {
  std::uintmax_t bytes = 0;
  for (const auto& entry : std::filesystem::recursive_directory_iterator(dir)) {
    if (entry.is_regular_file()) bytes += entry.file_size();
  }
  return bytes;
}

// The stored trajectories as KITTI pose files: DIR/poses/{ground_truth,stock,tuned}/NN.txt (the
// same bytes `galimo evaluate --poses-out` writes for those parameters).
Status WriteTrajectories(const report::ReportData& data, const std::filesystem::path& dir) {
  for (const report::SequenceRun& run : data.runs) {
    for (const auto& [name, poses] : {std::pair{"ground_truth", &run.ground_truth},
                                      std::pair{"stock", &run.stock}, std::pair{"tuned", &run.tuned}}) {
      if (poses->empty()) continue;
      std::error_code ec;
      std::filesystem::create_directories(dir / "poses" / name, ec);
      if (ec) return Status::Error("cannot create " + (dir / "poses" / name).string() + ": " + ec.message());
      if (Status s = WritePoses(dir / "poses" / name / (run.sequence + ".txt"), *poses); !s.ok()) return s;
    }
  }
  return Status::Ok();
}

// The results document with what a report draws, or the exit code after printing why not.
StatusOr<json> FetchReportResults(const ReportCommandOptions& opt) {
  StatusOr<ResolvedControl> target = Resolve(opt.target);
  if (!target.ok()) return target.status();
  wire::ControlRequest request;
  request.mutable_results()->set_job_id(opt.job);
  request.mutable_results()->set_with_report(true);
  StatusOr<wire::ControlReply> reply = CallCoordinator(*target, request, 30000);
  if (!reply.ok()) return reply.status();
  if (!reply->ok()) {
    std::string text;
    for (const std::string& e : reply->errors()) text += (text.empty() ? "" : "; ") + e;
    return Status::Error(text);
  }
  return json::parse(reply->json());
}

int RunReport(const ReportCommandOptions& opt) {
  const auto start = std::chrono::steady_clock::now();
  std::string why;
  if (!opt.render.IsValid(&why)) return Fail("report", why, kExitUsage);
  StatusOr<json> doc = FetchReportResults(opt);
  if (!doc.ok()) return Fail("report", doc.message());
  StatusOr<report::ReportData> data = ReportDataFromResults(*doc);
  if (!data.ok()) return Fail("report", data.message());
  if (data->history.empty()) return Fail("report", "job " + opt.job + " has no finished generation yet");
  if (Status written = report::WriteReport(*data, opt.out, opt.render); !written.ok()) {
    return Fail("report", written.message());
  }
  if (Status written = WriteTrajectories(*data, opt.out); !written.ok()) return Fail("report", written.message());
  const double seconds = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const std::filesystem::path index = std::filesystem::absolute(opt.out) / "index.html";
  const std::uintmax_t bytes = DirectoryBytes(opt.out);
  if (opt.json) {
    PrintJson({{"ok", true}, {"index", index.string()}, {"bytes", bytes}, {"seconds", seconds},
               {"job_state", data->state}});
  } else {
    std::cout << "report of job " << opt.job << " (" << data->state << "): " << index.string()
              << "  (" << (bytes + 512) / 1024 << " KiB, " << seconds << " s)\n";
  }
  return kExitOk;
}

}  // namespace

void AddReportCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<ReportCommandOptions>();
  CLI::App* cmd = app.add_subcommand(
      "report", "Write a job's tuning report: index.html (opens from disk, no network), every "
                "figure as SVG and PDF, the data of each as CSV, the stored trajectories as KITTI "
                "pose files (poses/{ground_truth,stock,tuned}/NN.txt)");
  AddControlTargetOptions(*cmd, opt->target);
  cmd->add_option("job", opt->job, "job id")->required();
  cmd->add_option("--out", opt->out, "the report's directory (created; figures rewritten in place)")
      ->required();
  cmd->add_option("--gnuplot", opt->render.gnuplot, "the gnuplot executable that draws the figures")
      ->capture_default_str();
  cmd->add_option("--font-pt", opt->render.font_pt, "base font size of the figures [pt]")
      ->capture_default_str();
  cmd->add_flag("--json", opt->json, "print {ok, index, bytes, seconds, job_state}");
  cmd->footer(
      "Figures: convergence (best/mean/worst fitness, stock, holdout), the population's parameters, "
      "top-view trajectories, APE per frame, KITTI errors against path length and speed, "
      "sensitivity, evaluation times and worker utilisation. Figures whose data the job did not "
      "produce (no holdout, no report: section in its YAML) are left out with a note. A running "
      "job gives a report of what is done so far. Needs gnuplot (Debian gnuplot-nox).");
  cmd->callback([opt, &exit_code] { exit_code = RunReport(*opt); });
}

}  // namespace galimo::cli
