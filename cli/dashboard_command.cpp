// `galimo dashboard`: a read-only control client that serves a live page of the coordinator's
// jobs and workers (cpp-httplib). A poller thread asks the coordinator every --interval-s and
// keeps one snapshot; the page fetches /api/state and each job's convergence chart (drawn by
// the report's own chart code, cli/report/charts.hpp) and redraws without reloading.

#include <atomic>
#include <chrono>
#include <csignal>
#include <fstream>
#include <iostream>
#include <map>
#include <memory>
#include <mutex>
#include <thread>

#include <CLI/CLI.hpp>
#include <nlohmann/json.hpp>
#include <spdlog/spdlog.h>
#include <zmq.hpp>

#include "cli/cli.hpp"
#include "cli/commands.hpp"
#include "cli/control_client.hpp"
#include "cli/dashboard_page.hpp"
#include "cli/report/charts.hpp"
#include "cli/report_source.hpp"

// Last: it brings <resolv.h>, whose _res macro breaks Eigen headers included after it.
#include <httplib.h>

namespace galimo::cli {
namespace {

using nlohmann::json;

std::atomic<bool> g_stop{false};
void OnSignal(int) { g_stop = true; }

struct DashboardOptions {
  ControlTarget target;
  std::string listen = "http://127.0.0.1:8080";
  std::string url_file;
  double interval_s = 1.0;
  report::RenderOptions render;
};

struct Listen {
  std::string host;
  int port = 0;
};

StatusOr<Listen> ParseListen(const std::string& text) {
  std::string rest = text;
  if (rest.rfind("http://", 0) == 0) rest = rest.substr(7);
  const std::size_t colon = rest.rfind(':');
  if (colon == std::string::npos || colon == 0) {
    return Status::Error("--listen '" + text + "': expected http://HOST:PORT");
  }
  Listen listen{rest.substr(0, colon), 0};
  try {
    std::size_t used = 0;
    listen.port = std::stoi(rest.substr(colon + 1), &used);
    if (used != rest.size() - colon - 1 || listen.port < 0 || listen.port > 65535) throw std::out_of_range("");
  } catch (const std::exception&) {
    return Status::Error("--listen '" + text + "': the port must be 0-65535");
  }
  return listen;
}

bool IsLoopback(const std::string& host) {
  return host == "localhost" || host == "::1" || host.rfind("127.", 0) == 0;
}

// One job as the poller last saw it: the results are fetched again, and the chart drawn again,
// only when the job's completed generations or state change.
struct JobView {
  int generation = -1;
  std::string state;
  json history = json::array();
  json stock_fitness;
  int chart_version = 0;
  std::string svg;
};

class Dashboard {
 public:
  // Until the first answer the page says whom it waits for: the server listens at once, and the
  // first request may take the whole control timeout (a coordinator down, a key it refuses).
  Dashboard(ResolvedControl target, const DashboardOptions& options)
      : target_(std::move(target)), options_(options),
        snapshot_{{"jobs", json::array()},
                  {"workers", json::array()},
                  {"error", CoordinatorError("no answer yet")},
                  {"updated_unix_s", UnixSeconds()}} {}

  // Asks the coordinator once and replaces the snapshot (on failure keeps the last data and
  // says why, so the page shows a stale state as stale).
  void Poll() {
    json state = {{"updated_unix_s", UnixSeconds()}, {"error", nullptr}};
    std::string error;
    StatusOr<json> status = Ask(StatusRequest(), &error);
    StatusOr<json> workers = status.ok() ? Ask(WorkersRequest(), &error) : status.status();
    std::lock_guard<std::mutex> lock(mutex_);
    if (!status.ok() || !workers.ok()) {
      state = snapshot_;
      state["error"] = CoordinatorError(error);
      state["updated_unix_s"] = UnixSeconds();
      snapshot_ = state;
      return;
    }
    state["jobs"] = json::array();
    for (json job : (*status)["jobs"]) {
      JobView& view = Refresh(job);
      job["history"] = view.history;
      job["stock_fitness"] = view.stock_fitness;
      job["chart"] = "/chart/" + job["job"].get<std::string>() + ".svg?v=" +
                     std::to_string(view.chart_version);
      state["jobs"].push_back(job);
    }
    state["workers"] = (*workers)["workers"];
    state["service"] = (*status)["service"];
    snapshot_ = state;
  }

  std::string Snapshot() const {
    std::lock_guard<std::mutex> lock(mutex_);
    return snapshot_.dump(-1, ' ', false, json::error_handler_t::replace);
  }

  std::optional<std::string> Chart(const std::string& job) const {
    std::lock_guard<std::mutex> lock(mutex_);
    auto it = jobs_.find(job);
    if (it == jobs_.end() || it->second.svg.empty()) return std::nullopt;
    return it->second.svg;
  }

 private:
  std::string CoordinatorError(const std::string& what) const {
    return "coordinator " + target_.endpoint + ": " + what;
  }
  static double UnixSeconds() {
    return std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
  }
  static wire::ControlRequest StatusRequest() {
    wire::ControlRequest request;
    request.mutable_status();
    return request;
  }
  static wire::ControlRequest WorkersRequest() {
    wire::ControlRequest request;
    request.mutable_workers();
    return request;
  }

  StatusOr<json> Ask(const wire::ControlRequest& request, std::string* error) {
    StatusOr<wire::ControlReply> reply = CallCoordinator(target_, request, kControlTimeoutMs, &context_);
    if (!reply.ok()) return *error = reply.message(), reply.status();
    if (!reply->ok()) {
      *error = reply->errors_size() ? reply->errors(0) : "refused";
      return Status::Error(*error);
    }
    return json::parse(reply->json());
  }

  // Called with mutex_ held (the coordinator is asked under it: one poller, short requests).
  JobView& Refresh(const json& job) {
    const std::string id = job["job"].get<std::string>();
    JobView& view = jobs_[id];
    const int generation = job["generation"].get<int>();
    const std::string state = job["state"].get<std::string>();
    if (generation == view.generation && state == view.state) return view;
    wire::ControlRequest request;
    request.mutable_results()->set_job_id(id);
    std::string error;
    StatusOr<json> results = Ask(request, &error);
    if (!results.ok()) return view;  // tried again at the next poll
    StatusOr<report::ReportData> data = ReportDataFromResults(*results);
    if (!data.ok()) return spdlog::warn("job {}: {}", id, data.message()), view;
    StatusOr<std::string> svg = report::ConvergenceSvg(*data, options_.render);
    if (!svg.ok()) return spdlog::warn("job {} chart: {}", id, svg.message()), view;
    view.generation = generation;
    view.state = state;
    view.history = (*results)["history"];
    for (json& h : view.history) {  // the commit time, for the page's "shown after"
      for (const json& d : (*results)["generation_details"]) {
        if (d["generation"] == h["generation"]) h["finished_unix_s"] = d["finished_unix_s"];
      }
    }
    view.stock_fitness = (*results)["stock"]["fitness"];
    view.svg = std::move(*svg);
    ++view.chart_version;
    return view;
  }

  ResolvedControl target_;
  DashboardOptions options_;
  zmq::context_t context_{1};
  mutable std::mutex mutex_;
  json snapshot_;
  std::map<std::string, JobView> jobs_;
};

void Serve(httplib::Server& server, const Dashboard& dashboard) {
  server.Get("/", [](const httplib::Request&, httplib::Response& res) {
    res.set_content(std::string(DashboardPage()), "text/html; charset=utf-8");
  });
  server.Get("/api/state", [&dashboard](const httplib::Request&, httplib::Response& res) {
    res.set_header("Cache-Control", "no-store");
    res.set_content(dashboard.Snapshot(), "application/json");
  });
  server.Get(R"(/chart/(\d+)\.svg)", [&dashboard](const httplib::Request& req, httplib::Response& res) {
    std::optional<std::string> svg = dashboard.Chart(req.matches[1]);
    if (!svg) {
      res.status = 404;
      return res.set_content("no chart for job " + std::string(req.matches[1]), "text/plain");
    }
    res.set_content(*svg, "image/svg+xml");
  });
  server.set_default_headers({{"X-Content-Type-Options", "nosniff"},
                              {"Content-Security-Policy",
                               "default-src 'self'; style-src 'self' 'unsafe-inline'; "
                               "script-src 'self' 'unsafe-inline'; img-src 'self' data:"}});
}

Status WriteUrlFile(const std::string& path, const std::string& url) {
  const std::string temporary = path + ".tmp";
  {
    std::ofstream out(temporary);
    out << url << '\n';
    if (!out) return Status::Error("cannot write " + temporary);
  }
  std::error_code ec;
  std::filesystem::rename(temporary, path, ec);
  if (ec) return Status::Error("cannot rename " + temporary + " to " + path + ": " + ec.message());
  return Status::Ok();
}

int RunDashboard(const DashboardOptions& opt) {
  std::string why;
  if (!opt.render.IsValid(&why)) return Fail("dashboard", why, kExitUsage);
  if (!(opt.interval_s >= 0.1 && opt.interval_s <= 60)) {
    return Fail("dashboard", "--interval-s must be in [0.1, 60]", kExitUsage);
  }
  StatusOr<Listen> listen = ParseListen(opt.listen);
  if (!listen.ok()) return Fail("dashboard", listen.message(), kExitUsage);
  StatusOr<ResolvedControl> target = Resolve(opt.target);
  if (!target.ok()) return Fail("dashboard", target.message(), kExitUsage);
  Dashboard dashboard(*target, opt);  // the poller thread asks the coordinator first
  httplib::Server server;
  Serve(server, dashboard);
  const int port = listen->port == 0 ? server.bind_to_any_port(listen->host)
                                     : (server.bind_to_port(listen->host, listen->port) ? listen->port : -1);
  if (port < 0) return Fail("dashboard", "cannot listen on " + opt.listen + " (in use, or no such address)");
  const std::string url = "http://" + listen->host + ":" + std::to_string(port) + "/";
  if (!IsLoopback(listen->host)) {
    spdlog::warn("the dashboard listens on {}: anyone who reaches it sees the jobs and workers", url);
  }
  if (!opt.url_file.empty()) {
    if (Status s = WriteUrlFile(opt.url_file, url); !s.ok()) return Fail("dashboard", s.message());
  }
  std::cout << "galimo dashboard: " << url << " (coordinator " << target->endpoint << ")" << std::endl;
  std::signal(SIGTERM, OnSignal);
  std::signal(SIGINT, OnSignal);
  std::thread poller([&] {
    while (!g_stop) {
      const auto next = std::chrono::steady_clock::now() + std::chrono::duration<double>(opt.interval_s);
      dashboard.Poll();
      while (!g_stop && std::chrono::steady_clock::now() < next) {
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
    }
    server.stop();
  });
  server.listen_after_bind();
  g_stop = true;
  poller.join();
  return kExitOk;
}

}  // namespace

void AddDashboardCommand(CLI::App& app, int& exit_code) {
  auto opt = std::make_shared<DashboardOptions>();
  CLI::App* cmd = app.add_subcommand(
      "dashboard", "Serve a live page of the coordinator's jobs (state, generation k of N, tasks, "
                   "ETA, the convergence chart) and workers, updated every --interval-s");
  AddControlTargetOptions(*cmd, opt->target);
  cmd->add_option("--listen", opt->listen,
                  "where the page is served, http://HOST:PORT (port 0: any free one; a host other "
                  "than loopback shows the jobs to everyone who reaches it)")
      ->capture_default_str();
  cmd->add_option("--url-file", opt->url_file, "write the page's URL to this file once it listens");
  cmd->add_option("--interval-s", opt->interval_s, "how often the coordinator is asked [s], [0.1, 60]")
      ->capture_default_str();
  cmd->add_option("--gnuplot", opt->render.gnuplot, "the gnuplot executable that draws the charts")
      ->capture_default_str();
  cmd->footer(
      "Read-only: it only asks (status, workers, results); with keys give it a read-only client "
      "key (--secret-key). GET / is the page, /api/state the JSON behind it ({updated_unix_s, "
      "error, jobs: [status of each job + history, stock_fitness, chart], workers: [...], "
      "service}), /chart/JOB.svg the convergence chart. Stop with SIGINT or SIGTERM.");
  cmd->callback([opt, &exit_code] { exit_code = RunDashboard(*opt); });
}

}  // namespace galimo::cli
