// `galimo submit | status | results | cancel | resume | workers`: the control clients.
// Each sends one request to the coordinator's control endpoint and prints the reply (the JSON
// document as is with --json, a readable form otherwise).

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>

#include "cli/cli.hpp"
#include "cli/control_client.hpp"
#include "cli/commands.hpp"

namespace galimo::cli {
namespace {

using nlohmann::json;

struct ControlOptions {
  ControlTarget target;
  std::string job;
  std::string file;
  bool json = false;
  bool watch = false;
  double interval_s = 1.0;
  std::string export_dir;
  int generations = 0;
  int from_generation = -1;
};

// Sends `request`; on failure prints the error(s) and returns the exit code in *code.
std::optional<wire::ControlReply> Call(const std::string& command, const ControlOptions& opt,
                                       const wire::ControlRequest& request, int* code) {
  const StatusOr<ResolvedControl> target = Resolve(opt.target);
  if (!target.ok()) {
    *code = Fail(command, target.message(), kExitUsage);
    return std::nullopt;
  }
  StatusOr<wire::ControlReply> reply = CallCoordinator(*target, request);
  if (!reply.ok()) {
    *code = Fail(command, reply.message());
    return std::nullopt;
  }
  if (!reply->ok()) {
    if (opt.json) {
      PrintJson({{"ok", false}, {"errors", std::vector<std::string>(reply->errors().begin(),
                                                                    reply->errors().end())}});
    } else {
      std::string text = reply->errors_size() == 1 ? reply->errors(0) : "refused:";
      if (reply->errors_size() > 1) {
        for (const std::string& e : reply->errors()) text += "\n  - " + e;
      }
      Fail(command, text);
    }
    *code = kExitFailure;
    return std::nullopt;
  }
  *code = kExitOk;
  return *reply;
}

std::string Number(const json& v, int precision = 6) {
  if (v.is_null()) return "-";
  std::ostringstream s;
  s << std::setprecision(precision) << v.get<double>();
  return s.str();
}

int RunSubmit(const ControlOptions& opt) {
  std::ifstream in(opt.file);
  if (!in) return Fail("submit", "cannot read " + opt.file);
  std::stringstream text;
  text << in.rdbuf();
  wire::ControlRequest request;
  request.mutable_submit()->set_yaml(text.str());
  request.mutable_submit()->set_source(opt.file);
  int code = 0;
  std::optional<wire::ControlReply> reply = Call("submit", opt, request, &code);
  if (!reply) return code;
  if (opt.json) PrintJson({{"ok", true}, {"job", reply->job_id()}});
  else std::cout << reply->job_id() << '\n';
  return kExitOk;
}

std::string StatusLine(const json& s) {
  std::ostringstream out;
  out << "job " << s["job"].get<std::string>() << " (" << s["name"].get<std::string>() << ") "
      << s["state"].get<std::string>() << ": generation " << s["generation"] << "/"
      << s["generations"];
  if (s["phase"] == "final") out << " + final evaluation of best and stock";
  out << ", tasks " << s["tasks"]["done"] << " done / " << s["tasks"]["running"] << " running / "
      << s["tasks"]["queued"] << " queued, best " << Number(s["best_fitness"]) << ", mean "
      << Number(s["mean_fitness"]) << ", workers " << s["workers"] << ", "
      << Number(s["rate_tasks_per_s"], 3) << " tasks/s, ETA "
      << (s["eta_s"].is_null() ? std::string("-") : Number(s["eta_s"], 3) + " s");
  return out.str();
}

int StatusOnce(const ControlOptions& opt, bool redraw, bool* finished) {
  wire::ControlRequest request;
  request.mutable_status()->set_job_id(opt.job);
  int code = 0;
  std::optional<wire::ControlReply> reply = Call("status", opt, request, &code);
  if (!reply) return code;
  const json doc = json::parse(reply->json());
  *finished = !opt.job.empty() && doc["state"] != "running" && doc["state"] != "queued";
  if (opt.json) {
    PrintJson(doc);
  } else if (!opt.job.empty()) {
    std::cout << (redraw ? "\r\033[K" : "") << StatusLine(doc) << (redraw ? "" : "\n") << std::flush;
  } else {
    if (redraw) std::cout << "\033[2J\033[H";
    std::cout << doc["workers"] << " worker(s), " << doc["jobs"].size() << " job(s)\n";
    for (const json& job : doc["jobs"]) std::cout << "  " << StatusLine(job) << '\n';
    std::cout << std::flush;
  }
  return kExitOk;
}

int RunStatus(const ControlOptions& opt) {
  bool finished = false;
  if (!opt.watch) return StatusOnce(opt, false, &finished);
  while (true) {
    if (int code = StatusOnce(opt, !opt.json, &finished); code != kExitOk) return code;
    if (finished) break;
    std::this_thread::sleep_for(std::chrono::duration<double>(opt.interval_s));
  }
  if (!opt.json) std::cout << '\n';
  return kExitOk;
}

void PrintErrorsTable(const json& best, const json& stock, const std::vector<std::string>& seqs) {
  std::cout << "  sequence   best t_err%   best APE m   stock t_err%  stock APE m\n";
  for (const std::string& s : seqs) {
    auto cell = [&](const json& errors, const char* key) {
      if (errors.is_null() || !errors.contains(s) || errors[s].is_null()) return std::string("-");
      return Number(errors[s][key]);
    };
    std::printf("  %-9s %12s %12s %14s %12s\n", s.c_str(), cell(best, "t_err_pct").c_str(),
                cell(best, "ape_rmse_m").c_str(), cell(stock, "t_err_pct").c_str(),
                cell(stock, "ape_rmse_m").c_str());
  }
}

void PrintResults(const json& r) {
  std::cout << "job " << r["job"].get<std::string>() << " (" << r["name"].get<std::string>()
            << ") " << r["state"].get<std::string>() << ", " << r["generations_done"]
            << " generation(s); evaluations: " << r["evaluations"]["unique"] << " run, "
            << r["evaluations"]["cache_hits"] << " cache hits, " << r["evaluations"]["failed"]
            << " failed, " << r["evaluations"]["retried"] << " retried\n";
  if (!r["best"].is_null()) {
    std::cout << "best " << r["best"]["chromosome"].get<std::string>() << "  fitness "
              << Number(r["best"]["fitness"]) << "  params " << r["best"]["params"].dump() << '\n';
  }
  std::cout << "stock fitness " << Number(r["stock"]["fitness"]) << "  params "
            << r["stock"]["params"].dump() << '\n';
  std::cout << "fitness sequences (" << r["metric"].get<std::string>() << ", "
            << r["fitness"].get<std::string>() << "):\n";
  PrintErrorsTable(r["best"].is_null() ? json() : r["best"]["errors"], r["stock"]["errors"],
                   r["sequences"].get<std::vector<std::string>>());
  if (!r["holdout_sequences"].empty()) {
    std::cout << "holdout sequences:\n";
    PrintErrorsTable(r["holdout"]["best"], r["holdout"]["stock"],
                     r["holdout_sequences"].get<std::vector<std::string>>());
  }
  std::cout << "history (generation, best, mean, best chromosome):\n";
  for (const json& h : r["history"]) {
    std::cout << "  " << h["generation"] << "  " << Number(h["best_fitness"]) << "  "
              << Number(h["mean_fitness"]) << "  " << h["best_chromosome"].get<std::string>()
              << '\n';
  }
}

std::string Csv(const json& v) {
  if (v.is_null()) return "";
  if (v.is_string()) return "\"" + v.get<std::string>() + "\"";
  return v.dump();
}

Status Export(const json& r, const std::filesystem::path& dir) {
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) return Status::Error(dir.string() + ": " + ec.message());
  std::ofstream params(dir / "best_params.yaml");
  params << "# best parameters of job " << r["job"].get<std::string>() << " ("
         << r["name"].get<std::string>() << "), fitness " << Number(r["best"]["fitness"], 17)
         << "\n# chromosome " << r["best"]["chromosome"].get<std::string>() << '\n';
  for (const auto& [key, value] : r["best"]["params"].items()) params << key << ": " << value << '\n';
  std::ofstream history(dir / "history.csv");
  history << "generation,best_fitness,mean_fitness,best_chromosome\n";
  for (const json& h : r["history"]) {
    history << h["generation"] << ',' << h["best_fitness"] << ',' << h["mean_fitness"] << ','
            << h["best_chromosome"].get<std::string>() << '\n';
  }
  std::ofstream evaluations(dir / "evaluations.csv");
  const std::vector<std::string> keys = {"generation", "params", "sequence", "task", "attempt",
                                         "source", "status", "t_err_pct", "r_err_deg_per_m",
                                         "ape_rmse_m", "frames", "total_s", "worker", "message"};
  for (std::size_t i = 0; i < keys.size(); ++i) evaluations << (i ? "," : "") << keys[i];
  evaluations << '\n';
  for (const json& e : r["all_evaluations"]) {
    for (std::size_t i = 0; i < keys.size(); ++i) evaluations << (i ? "," : "") << Csv(e[keys[i]]);
    evaluations << '\n';
  }
  if (!params || !history || !evaluations) return Status::Error("writing " + dir.string() + " failed");
  return Status::Ok();
}

int RunResults(const ControlOptions& opt) {
  wire::ControlRequest request;
  request.mutable_results()->set_job_id(opt.job);
  request.mutable_results()->set_with_evaluations(!opt.export_dir.empty());
  int code = 0;
  std::optional<wire::ControlReply> reply = Call("results", opt, request, &code);
  if (!reply) return code;
  json doc = json::parse(reply->json());
  if (!opt.export_dir.empty()) {
    if (doc["best"].is_null()) return Fail("results", "job " + opt.job + " has no result yet to export");
    if (Status s = Export(doc, opt.export_dir); !s.ok()) return Fail("results", s.message());
    doc.erase("all_evaluations");
  }
  if (opt.json) PrintJson(doc);
  else PrintResults(doc);
  return kExitOk;
}

int RunSimple(const std::string& command, const ControlOptions& opt, wire::ControlRequest request,
              const std::string& done) {
  int code = 0;
  std::optional<wire::ControlReply> reply = Call(command, opt, request, &code);
  if (!reply) return code;
  if (opt.json) PrintJson({{"ok", true}, {"job", reply->job_id()}});
  else std::cout << done << ' ' << reply->job_id() << '\n';
  return kExitOk;
}

int RunWorkers(const ControlOptions& opt) {
  wire::ControlRequest request;
  request.mutable_workers();
  int code = 0;
  std::optional<wire::ControlReply> reply = Call("workers", opt, request, &code);
  if (!reply) return code;
  const json doc = json::parse(reply->json());
  if (opt.json) return PrintJson(doc), kExitOk;
  std::cout << doc["workers"].size() << " worker(s)\n";
  for (const json& w : doc["workers"]) {
    const std::string key = w["key"].get<std::string>();
    std::cout << "  " << w["id"].get<std::string>() << (key.empty() ? "" : "  key " + key) << "  "
              << w["state"].get<std::string>() << "  " << w["evaluator"].get<std::string>() << " ("
              << w["pipeline_hash"].get<std::string>() << ")  tasks done " << w["tasks_done"]
              << "  datasets";
    for (const auto& [name, seqs] : w["datasets"].items()) std::cout << ' ' << name << '(' << seqs.size() << ')';
    if (!w["quarantine_reason"].is_null()) {
      std::cout << "\n      quarantined for " << std::lround(w["quarantine_left_s"].get<double>())
                << " s more: " << w["quarantine_reason"].get<std::string>();
    }
    std::cout << '\n';
  }
  return kExitOk;
}

CLI::App* AddCommand(CLI::App& app, const std::string& name, const std::string& help,
                     std::shared_ptr<ControlOptions> opt, bool with_json = true) {
  CLI::App* cmd = app.add_subcommand(name, help);
  AddControlTargetOptions(*cmd, opt->target);
  if (with_json) cmd->add_flag("--json", opt->json, "print the reply as JSON");
  cmd->footer("No coordinator answering within 5 s: exit 1 with a message.");
  return cmd;
}

void AddSubmitCommand(CLI::App& app, int& exit_code) {
  auto submit = std::make_shared<ControlOptions>();
  CLI::App* cmd = AddCommand(app, "submit", "Submit a job file (prints the job id); an invalid "
                                            "file is refused with every problem listed", submit);
  cmd->add_option("job_file", submit->file, "the job YAML (see configs/jobs/example.yaml)")->required();
  cmd->callback([submit, &exit_code] { exit_code = RunSubmit(*submit); });
}

void AddStatusCommand(CLI::App& app, int& exit_code) {
  auto status = std::make_shared<ControlOptions>();
  CLI::App* cmd = AddCommand(app, "status", "Progress of one job or of all", status);
  cmd->add_option("job", status->job, "job id (default: every job)");
  cmd->add_flag("--watch", status->watch, "redraw every --interval-s until the job ends");
  cmd->add_option("--interval-s", status->interval_s, "redraw period of --watch [s]")->capture_default_str();
  cmd->footer("JSON of one job: job, name, state (queued|running|done|cancelled), generation "
              "(completed), generations, phase, tasks {done, running, queued}, best_fitness, "
              "mean_fitness, workers, rate_tasks_per_s, eta_s, message (why a running job waits, "
              "e.g. every eligible worker quarantined). Without JOB: {jobs: [...], workers, "
              "service {tasks_dispatched, results_accepted, late_results, refused_results (not "
              "from the lease holder), machine_failures, adopted_tasks, handshakes_refused, "
              "control_refused, messages_dropped, latency_p50_ms, latency_p99_ms, "
              "authentication (curve|none), uptime_s}}.");
  cmd->callback([status, &exit_code] { exit_code = RunStatus(*status); });
}

void AddResultsCommand(CLI::App& app, int& exit_code) {
  auto results = std::make_shared<ControlOptions>();
  CLI::App* cmd = AddCommand(app, "results", "Best chromosome and parameters, best vs stock per sequence "
                                   "and on the holdout, per-generation history", results);
  cmd->add_option("job", results->job, "job id")->required();
  cmd->add_option("--export", results->export_dir,
                  "write DIR/best_params.yaml, DIR/history.csv, DIR/evaluations.csv");
  cmd->footer("JSON: job, name, state, generations_done, evaluations {unique, cache_hits, failed, "
              "retried}, best {chromosome, params, fitness, errors {SEQ: {...}}}, stock (same), "
              "holdout {best, stock}, history [{generation, best_fitness, mean_fitness, "
              "best_chromosome}], metric, fitness, sequences, holdout_sequences.");
  cmd->callback([results, &exit_code] { exit_code = RunResults(*results); });
}

void AddCancelCommand(CLI::App& app, int& exit_code) {
  auto cancel = std::make_shared<ControlOptions>();
  CLI::App* cmd = AddCommand(app, "cancel", "Stop a running job (resume continues it)", cancel);
  cmd->add_option("job", cancel->job, "job id")->required();
  cmd->callback([cancel, &exit_code] {
    wire::ControlRequest request;
    request.mutable_cancel()->set_job_id(cancel->job);
    exit_code = RunSimple("cancel", *cancel, request, "cancelled job");
  });
}

void AddResumeCommand(CLI::App& app, int& exit_code) {
  auto resume = std::make_shared<ControlOptions>();
  CLI::App* cmd = AddCommand(app, "resume", "Continue a finished or cancelled job, or fork a new job from "
                                  "a generation's checkpoint", resume);
  cmd->add_option("job", resume->job, "job id")->required();
  cmd->add_option("--generations", resume->generations,
                  "run this many more generations (default: up to the job's own total)");
  cmd->add_option("--from-generation", resume->from_generation,
                  "fork a NEW job continuing from the checkpoint of generation K (0-based)");
  cmd->callback([resume, &exit_code] {
    wire::ControlRequest request;
    request.mutable_resume()->set_job_id(resume->job);
    request.mutable_resume()->set_generations(resume->generations);
    request.mutable_resume()->set_fork(resume->from_generation >= 0);
    request.mutable_resume()->set_from_generation(std::max(0, resume->from_generation));
    exit_code = RunSimple("resume", *resume, request, "running job");
  });
}

void AddWorkersCommand(CLI::App& app, int& exit_code) {
  auto workers = std::make_shared<ControlOptions>();
  CLI::App* cmd = AddCommand(app, "workers", "The workers connected to the coordinator", workers);
  cmd->footer("JSON: {workers: [{id, key (its CURVE key's name, \"\" without keys), evaluator, "
              "pipeline_hash, version, capacity, state (joining|idle|busy|stopping|quarantined), "
              "quarantine_reason, quarantine_left_s, last_failure, tasks, progress, tasks_done, "
              "last_seen_s, connected_s, datasets {NAME: {SEQ: {fingerprint, frames}}}}]}");
  cmd->callback([workers, &exit_code] { exit_code = RunWorkers(*workers); });
}

}  // namespace

void AddControlCommands(CLI::App& app, int& exit_code) {
  AddSubmitCommand(app, exit_code);
  AddStatusCommand(app, exit_code);
  AddResultsCommand(app, exit_code);
  AddCancelCommand(app, exit_code);
  AddResumeCommand(app, exit_code);
  AddWorkersCommand(app, exit_code);
}

}  // namespace galimo::cli
