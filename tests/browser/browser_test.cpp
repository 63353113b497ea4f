// The dashboard and the report in headless Chromium, with assertions on what a person would see:
// the generation number, one point per finished generation in the convergence chart, one row per
// worker, no script errors; and the JSON behind the page, the stored trajectories (equal to
// `galimo evaluate --poses-out`, byte for byte) and the sensitivity tasks.

#include <chrono>
#include <cstdio>
#include <regex>

#include <gtest/gtest.h>

#include "tests/service/cluster_util.hpp"

#include <httplib.h>  // last: its <resolv.h> breaks Eigen headers included after it

namespace galimo::testing {
namespace {

const std::filesystem::path kScreenshots = std::filesystem::path(GALIMO_BUILD_DIR) / "screenshots";

bool OnPath(const std::string& program) {
  return std::system(("command -v " + program + " >/dev/null 2>&1").c_str()) == 0;
}

// Runs a shell command; its stdout, or "" with a test failure when it fails.
std::string Shell(const std::string& command) {
  std::string out;
  FILE* pipe = ::popen(command.c_str(), "r");
  if (!pipe) return ADD_FAILURE() << "cannot run " << command, "";
  char buffer[65536];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  const int rc = ::pclose(pipe);
  EXPECT_EQ(rc, 0) << command;
  return out;
}

std::string Chromium(const std::string& what) {
  return "chromium --headless --no-sandbox --disable-gpu --hide-scrollbars " + what + " 2>/dev/null";
}

// The DOM after the page's scripts ran for `budget_ms` of (virtual) time.
std::string Dom(const std::string& url, int budget_ms = 3000) {
  return Shell(Chromium("--virtual-time-budget=" + std::to_string(budget_ms) + " --dump-dom '" + url + "'"));
}

void Screenshot(const std::string& url, const std::string& name, int height) {
  std::filesystem::create_directories(kScreenshots);
  const std::filesystem::path file = kScreenshots / name;
  std::filesystem::remove(file);
  Shell(Chromium("--virtual-time-budget=3000 --window-size=1280," + std::to_string(height) +
               " --screenshot='" + file.string() + "' '" + url + "'"));
  EXPECT_GT(std::filesystem::exists(file) ? std::filesystem::file_size(file) : 0, 10000u) << file;
}

int Count(const std::string& text, const std::regex& pattern) {
  return static_cast<int>(std::distance(std::sregex_iterator(text.begin(), text.end(), pattern),
                                        std::sregex_iterator()));
}

// The inner text of the element with `id` (first match; "" if none).
std::string ElementText(const std::string& dom, const std::string& id) {
  std::smatch m;
  const std::regex element("id=\"" + id + "\"[^>]*>([^<]*)");
  return std::regex_search(dom, m, element) ? m[1].str() : "";
}

// Points on the best-fitness curve of a gnuplot convergence chart inlined into `dom`: the <use>
// elements of the group `group_id` (cli/report/charts.hpp, ConvergenceSvg).
int ChartPoints(const std::string& dom, const std::string& group_id) {
  const std::size_t start = dom.find("id=\"" + group_id + "\"");
  if (start == std::string::npos) return 0;
  const std::size_t end = dom.find("</g>", start);
  return Count(dom.substr(start, end - start), std::regex("<use "));
}

class Dashboard {
 public:
  explicit Dashboard(Cluster& cluster, const std::vector<std::string>& extra = {}) : cluster_(cluster) {
    const std::string url_file = (cluster.dir() / "dashboard.url").string();
    std::vector<std::string> args = {GALIMO_BINARY, "dashboard", "--control", cluster.control().endpoint,
                                     "--listen", "http://127.0.0.1:0", "--url-file", url_file};
    args.insert(args.end(), extra.begin(), extra.end());
    pid_ = cluster.Start(args, "dashboard");
    EXPECT_TRUE(WaitFor([&] { return std::filesystem::exists(url_file); }, 10000));
    url_ = ReadText(url_file);
    url_.erase(url_.find_last_not_of("\n") + 1);
  }
  const std::string& url() const { return url_; }
  json State() {
    const std::regex split("http://([^:/]+):(\\d+)/");
    std::smatch m;
    if (!std::regex_match(url_, m, split)) return ADD_FAILURE() << url_, json();
    httplib::Client client(m[1].str(), std::stoi(m[2].str()));
    const httplib::Result res = client.Get("/api/state");
    if (!res || res->status != 200) return json();
    return json::parse(res->body);
  }

 private:
  Cluster& cluster_;
  pid_t pid_ = 0;
  std::string url_;
};

const json* FindJob(const json& state, const std::string& job) {
  if (!state.contains("jobs")) return nullptr;
  for (const json& j : state["jobs"]) {
    if (j["job"] == job) return &j;
  }
  return nullptr;
}

TEST(DashboardBrowser, ShowsTheRunningJobItsGenerationsEveryWorkerAndNoErrors) {
  if (!OnPath("chromium") || !OnPath("gnuplot")) GTEST_SKIP() << "needs chromium and gnuplot (Debian chromium, gnuplot-nox)";
  Cluster cluster("dashboard");
  cluster.StartCoordinator();
  cluster.StartWorker("alpha", 250);  // slow enough that the job still runs for the screenshot
  cluster.StartWorker("beta", 250);
  Dashboard dashboard(cluster);
  const std::string job = Submit(cluster.control(), TestJobYaml(6, "watched"));
  // The JSON behind the page: a generation appears with the time it was committed; how long it
  // takes to show is what a person waits for (the page asks every second on top of this).
  std::vector<double> latencies;
  int seen = 0;
  ASSERT_TRUE(WaitFor([&] {
    const json state = dashboard.State();
    const json* j = FindJob(state, job);
    if (!j) return false;
    const double now = std::chrono::duration<double>(std::chrono::system_clock::now().time_since_epoch()).count();
    for (; seen < static_cast<int>((*j)["history"].size()); ++seen) {
      latencies.push_back(now - (*j)["history"][seen]["finished_unix_s"].get<double>());
    }
    return seen >= 2;
  }, 60000, 20));
  const std::string dom = Dom(dashboard.url());
  const json after = dashboard.State();
  std::smatch shown;
  ASSERT_TRUE(std::regex_search(dom, shown, std::regex("id=\"generation-" + job + "\"[^>]*data-value=\"(\\d+)\"")));
  const int generation = std::stoi(shown[1].str());
  EXPECT_GE(generation, 2);
  EXPECT_LE(generation, (*FindJob(after, job))["generation"].get<int>());
  EXPECT_NE(dom.find(std::to_string(generation) + " of 6"), std::string::npos);
  EXPECT_EQ(Count(dom, std::regex("<tr data-worker=")), 2) << "one row per worker";
  EXPECT_EQ(Count(dom, std::regex("<tr data-job=")), 1);
  EXPECT_EQ(ElementText(dom, "errors"), "") << "script errors on the page";
  std::smatch points;
  ASSERT_TRUE(std::regex_search(dom, points, std::regex("id=\"chart\"[^>]*data-points=\"(\\d+)\"")));
  EXPECT_EQ(ChartPoints(dom, "gnuplot_plot_1"), std::stoi(points[1].str()));
  Screenshot(dashboard.url(), "dashboard-running.png", 900);

  const json done = cluster.WaitDone(job, 120000);
  ASSERT_EQ(done["state"], "done");
  ASSERT_TRUE(WaitFor([&] {
    const json state = dashboard.State();
    const json* j = FindJob(state, job);
    return j && (*j)["state"] == "done";
  }, 10000));
  const std::string final_dom = Dom(dashboard.url());
  EXPECT_EQ(ChartPoints(final_dom, "gnuplot_plot_1"), 6) << "one point per finished generation";
  EXPECT_NE(final_dom.find("6 of 6"), std::string::npos);
  EXPECT_EQ(ElementText(final_dom, "errors"), "");
  Screenshot(dashboard.url(), "dashboard-done.png", 900);
  std::sort(latencies.begin(), latencies.end());
  std::printf("[ figure ] generation commit -> /api/state: median %.3f s, max %.3f s over %zu "
              "generations (the page asks every 1 s on top)\n",
              latencies[latencies.size() / 2], latencies.back(), latencies.size());
}

TEST(DashboardBrowser, AStoppedCoordinatorIsShownAsStaleNotAsAnEmptyPage) {
  if (!OnPath("chromium")) GTEST_SKIP() << "needs chromium (Debian chromium)";
  Cluster cluster("dashboard-stale");
  const pid_t coordinator = cluster.StartCoordinator();
  cluster.StartWorker("alpha", 20);
  Dashboard dashboard(cluster);
  const std::string job = Submit(cluster.control(), TestJobYaml(2, "stale"));
  cluster.WaitDone(job);
  ASSERT_TRUE(WaitFor([&] {
    const json state = dashboard.State();
    const json* j = FindJob(state, job);
    return j && (*j)["state"] == "done";
  }, 10000));
  cluster.Signal(coordinator, SIGKILL);
  ASSERT_TRUE(WaitFor([&] { return dashboard.State()["error"].is_string(); }, 15000));
  const std::string dom = Dom(dashboard.url());
  EXPECT_NE(ElementText(dom, "stale").find("coordinator"), std::string::npos) << ElementText(dom, "stale");
  EXPECT_EQ(Count(dom, std::regex("<tr data-job=")), 1) << "the last known jobs stay on the page";
}

TEST(DashboardBrowser, WithKeysItReadsWithAReadOnlyKeyAndAWrongKeyIsShownNotHidden) {
  if (!OnPath("chromium") || !OnPath("gnuplot")) GTEST_SKIP() << "needs chromium and gnuplot (Debian chromium, gnuplot-nox)";
  Cluster cluster("dashboard-keys");
  cluster.UseKeys({"alpha"});
  cluster.StartCoordinator();
  cluster.StartWorker("alpha", 20);
  const std::string pub = (cluster.dir() / "keys" / "coordinator.pub").string();
  std::ofstream(pub) << "name=coordinator\npublic=" << cluster.CoordinatorPublicKey() << '\n';
  const std::string job = Submit(cluster.control(), TestJobYaml(2, "keyed"));
  ASSERT_EQ(cluster.WaitDone(job)["state"], "done");
  Dashboard reader(cluster, {"--secret-key", cluster.SecretKey("reader"), "--coordinator-key", pub});
  ASSERT_TRUE(WaitFor([&] {
    const json state = reader.State();
    const json* j = FindJob(state, job);
    return j && (*j)["state"] == "done";
  }, 10000));
  const std::string dom = Dom(reader.url());
  EXPECT_EQ(Count(dom, std::regex("<tr data-worker=")), 1);
  EXPECT_EQ(ChartPoints(dom, "gnuplot_plot_1"), 2);
  // A key the coordinator does not list: the handshake is refused, and the page says so.
  cluster.MakeKey("stranger", "secret");
  Cluster other("dashboard-keys-url");  // its own directory for the second dashboard's URL file
  std::vector<std::string> args = {GALIMO_BINARY, "dashboard", "--control", cluster.control().endpoint,
                                   "--listen", "http://127.0.0.1:0", "--url-file",
                                   (other.dir() / "dashboard.url").string(), "--secret-key",
                                   cluster.SecretKey("stranger"), "--coordinator-key", pub};
  other.Start(args, "dashboard");
  // The page is served at once; it says "no answer yet" until the first request times out.
  ASSERT_TRUE(WaitFor([&] { return std::filesystem::exists(other.dir() / "dashboard.url"); }, 15000));
  std::string url = ReadText(other.dir() / "dashboard.url");
  url.erase(url.find_last_not_of("\n") + 1);
  const std::string refused = "key admitted";  // the control client's hint on a refused handshake
  std::string stale;
  EXPECT_TRUE(WaitFor([&] { return (stale = ElementText(Dom(url), "stale")).find(refused) != std::string::npos; },
                      20000, 500)) << stale;
}

}  // namespace
}  // namespace galimo::testing

namespace galimo::testing {
namespace {

// A LIMO job on two short generated sequences (fitness 04, holdout 00) with the overfitting curve
// and a sensitivity sweep, then its report: what index.html shows, the stored trajectories
// against `galimo evaluate --poses-out`, and the sweep's tasks.
TEST(ReportBrowser, ALimoJobsReportShowsEveryFigureAndItsTrajectoriesAreTheEvaluatedOnes) {
  if (!OnPath("chromium") || !OnPath("gnuplot")) GTEST_SKIP() << "needs chromium and gnuplot (Debian chromium, gnuplot-nox)";
  Cluster cluster("report");
  const std::string data = (cluster.dir() / "data").string();
  const std::string cache = (cluster.dir() / "cache").string();
  for (const auto& [scenario, sequence] : {std::pair{"urban", "04"}, std::pair{"suburban", "00"}}) {
    Shell(std::string(GALIMO_BINARY) + " synth --scenario " + scenario + " --sequence " + sequence +
        " --frames 30 --seed 5 --out " + data + " >/dev/null");
  }
  cluster.StartCoordinator();
  for (const char* id : {"alpha", "beta"}) {
    cluster.StartWorkerWith(id, {"--dataset", "synth=" + data, "--evaluator", "limo", "--cache-dir", cache});
  }
  const std::string job = Submit(cluster.control(),
      "name: reported\ndataset: synth\nsequences: ['04']\nholdout: ['00']\nmetric: kitti_t_err\n"
      "ga:\n  population: 4\n  generations: 2\n  seed: 3\n  seeds: [stock]\n"
      "report:\n  holdout_every: 1\n  sensitivity_points: 3\n");
  ASSERT_EQ(cluster.WaitDone(job, 240000)["state"], "done");

  wire::ControlRequest request;
  request.mutable_results()->set_job_id(job);
  request.mutable_results()->set_with_report(true);
  const json results = Control(cluster.control(), request);
  // The sweep: 5 parameters x 3 values around best and around stock, every one evaluated.
  ASSERT_EQ(results["report"]["sensitivity"].size(), 10u);
  for (const json& curve : results["report"]["sensitivity"]) {
    EXPECT_EQ(curve["values"].size(), 3u);
    for (const json& f : curve["fitness"]) EXPECT_TRUE(f.is_number()) << curve.dump();
  }
  EXPECT_EQ(results["report"]["holdout_curve"].size(), 2u) << "the best of both generations on 00";

  const std::filesystem::path out = std::filesystem::path(GALIMO_BUILD_DIR) / "browser-report";
  std::filesystem::remove_all(out);
  Shell(std::string(GALIMO_BINARY) + " report " + job + " --control " + cluster.control().endpoint +
      " --out " + out.string());
  const std::string best = results["best"]["chromosome"].get<std::string>();
  for (const auto& [name, flag] : {std::pair{"tuned", " --chromosome " + best}, std::pair{"stock", std::string()}}) {
    const std::filesystem::path evaluated = cluster.dir() / ("evaluated-" + std::string(name));
    Shell(std::string(GALIMO_BINARY) + " evaluate --dataset " + data + " --sequences 04,00 --cache-dir " +
        cache + flag + " --poses-out " + evaluated.string() + " >/dev/null");
    for (const char* sequence : {"04", "00"}) {
      const std::string stored = ReadText(out / "poses" / name / (std::string(sequence) + ".txt"));
      EXPECT_FALSE(stored.empty()) << name << " " << sequence;
      EXPECT_EQ(stored, ReadText(evaluated / (std::string(sequence) + ".txt"))) << name << " " << sequence;
    }
  }

  const std::string url = "file://" + (out / "index.html").string();
  const std::string dom = Dom(url, 1000);
  EXPECT_EQ(ChartPoints(dom, "convergence-gnuplot_plot_1"), 2) << "one point per generation";
  for (const char* figure : {"convergence", "parameters", "trajectories", "ape", "sensitivity", "timing"}) {
    EXPECT_NE(dom.find("id=\"" + std::string(figure) + "-"), std::string::npos) << figure << " missing";
    EXPECT_TRUE(std::filesystem::exists(out / "figures" / (std::string(figure) + ".pdf"))) << figure;
  }
  // 30 frames are some 30 m: the devkit's error figures need 100 m segments and say so instead.
  for (const char* figure : {"errors_length", "errors_speed"}) {
    EXPECT_NE(dom.find("(" + std::string(figure) + ") left out: no sequence is long enough"), std::string::npos)
        << figure;
  }
  EXPECT_EQ(Count(dom, std::regex("(src|href)=\"https?:")), 0) << "the report must open without network";
  Screenshot(url, "report.png", 2400);
}

}  // namespace
}  // namespace galimo::testing
