// Multi-host tests on one machine: a coordinator host and two worker hosts, each a network
// namespace of its own (NetnsLab, root only; skipped with the reason elsewhere), joined by veth
// pairs on 10.77.0.0/16 and nothing else. Links are cut with `ip link set DEV down`; no traffic
// ever leaves the lab's own addresses (the reference run uses 127.0.0.1 of the root namespace).

#include <signal.h>
#include <sys/stat.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iostream>
#include <memory>
#include <optional>
#include <set>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include <gtest/gtest.h>
#include <nlohmann/json.hpp>

#include "proto/endpoint_file.hpp"
#include "tests/common/temp_dir.hpp"
#include "tests/common/test_process.hpp"
#include "tests/multihost/netns_lab.hpp"

namespace galimo::testing {
namespace {

using nlohmann::json;
namespace fs = std::filesystem;

void WriteText(const fs::path& path, const std::string& text) { std::ofstream(path) << text; }

std::string Tail(const std::string& text, std::size_t max_chars = 3000) {
  return text.size() <= max_chars ? text : "..." + text.substr(text.size() - max_chars);
}

// On a failure, prints the end of every *.log in `dir` (before the scratch directory goes).
class LogsOnFailure {
 public:
  explicit LogsOnFailure(fs::path dir) : dir_(std::move(dir)) {}
  ~LogsOnFailure() {
    if (!::testing::Test::HasFailure()) return;
    std::error_code ec;
    for (const auto& entry : fs::recursive_directory_iterator(dir_, ec)) {
      if (entry.path().extension() != ".log") continue;
      std::cerr << "----- " << entry.path().filename().string() << " -----\n"
                << Tail(ReadText(entry.path())) << "\n";
    }
  }

 private:
  fs::path dir_;
};

std::string SkipReason() {
  std::string why;
  return NetnsLab::Available(&why) ? "" : "cannot make network namespaces here: " + why;
}

bool NamespaceExists(const std::string& name) { return fs::exists(fs::path("/run/netns") / name); }

// ---------------------------------------------------------------------------------------------
// The harness itself, without galimo: a TCP server in C answering one line to every client.

constexpr int kProbePort = 7700;

const char* const kLineServer = R"(import socket
s = socket.socket()
s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
s.bind(("0.0.0.0", 7700))
s.listen(8)
while True:
    c, _ = s.accept()
    c.sendall(b"hello from C\n")
    c.close()
)";

// True when a process in `ns` connects to address:7700 and reads the server's line.
bool Reachable(const NetnsLab& lab, const std::string& ns, const std::string& address) {
  const std::string script =
      "exec 3<>/dev/tcp/" + address + "/" + std::to_string(kProbePort) + " && head -n 1 <&3";
  const CommandResult r = lab.Run(ns, {"timeout", "2", "bash", "-c", script}, 5000);
  return r.exit_code == 0 && r.out == "hello from C\n";
}

TEST(NetnsLab, NamespacesAreIsolatedAndLinksCanBeCut) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  std::vector<std::string> names;
  pid_t server = -1;
  {
    std::string why;
    std::unique_ptr<NetnsLab> lab = NetnsLab::Create(2, &why);
    ASSERT_NE(lab, nullptr) << why;
    names = lab->namespaces();
    ASSERT_EQ(names.size(), 3u);
    for (const std::string& ns : names) EXPECT_TRUE(NamespaceExists(ns)) << ns;
    const std::string c = lab->coordinator_ns(), w1 = lab->worker_ns(0), w2 = lab->worker_ns(1);
    // The addresses exist inside the lab only.
    const std::string c_addresses = lab->Run(c, {"ip", "-4", "-o", "addr"}).out;
    EXPECT_NE(c_addresses.find("10.77.1.1/24"), std::string::npos) << c_addresses;
    EXPECT_NE(c_addresses.find("10.77.2.1/24"), std::string::npos) << c_addresses;
    EXPECT_NE(lab->Run(w1, {"ip", "-4", "-o", "addr"}).out.find("10.77.1.2/24"), std::string::npos);
    EXPECT_NE(lab->Run(w2, {"ip", "-4", "-o", "addr"}).out.find("10.77.2.2/24"), std::string::npos);
    EXPECT_EQ(RunCommand({"ip", "-4", "-o", "addr"}).out.find("10.77."), std::string::npos);

    const std::string log = (dir.path() / "server.log").string();
    server = lab->Spawn(c, {"python3", "-c", kLineServer}, log);
    ASSERT_GT(server, 0);
    ASSERT_TRUE(WaitFor([&] { return Reachable(*lab, w1, "10.77.1.1"); }, 10000)) << ReadText(log);
    EXPECT_TRUE(Reachable(*lab, w2, "10.77.2.1"));
    // A worker host has a route to its own link only (no route: fails at once, sends nothing).
    EXPECT_FALSE(Reachable(*lab, w1, "10.77.2.1"));
    EXPECT_FALSE(Reachable(*lab, w2, "10.77.1.1"));

    ASSERT_TRUE(lab->LinkDown(0));
    EXPECT_FALSE(Reachable(*lab, w1, "10.77.1.1"));
    EXPECT_TRUE(Reachable(*lab, w2, "10.77.2.1"));
    ASSERT_TRUE(lab->LinkUp(0));
    EXPECT_TRUE(WaitFor([&] { return Reachable(*lab, w1, "10.77.1.1"); }, 5000));
  }
  for (const std::string& ns : names) EXPECT_FALSE(NamespaceExists(ns)) << ns << " still exists";
  const std::string listed = RunCommand({"ip", "netns", "list"}).out;
  for (const std::string& ns : names) EXPECT_EQ(listed.find(ns), std::string::npos) << listed;
  EXPECT_NE(::kill(server, 0), 0) << "the server in C outlived the lab";
}

TEST(NetnsLab, StaleNamespacesOfAKilledRunAreRemoved) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  // A pid that no longer runs stands for a test process killed before its destructor.
  const pid_t dead = ::fork();
  if (dead == 0) std::_Exit(0);
  ASSERT_EQ(WaitExit(dead, 5000), 0);
  const std::string stale = "glm-" + std::to_string(dead) + "-c";
  ASSERT_EQ(RunCommand({"ip", "netns", "add", stale}).exit_code, 0);
  const pid_t leftover = SpawnCommand({"ip", "netns", "exec", stale, "sleep", "60"}, "/dev/null");
  ASSERT_TRUE(WaitFor([&] { return !RunCommand({"ip", "netns", "pids", stale}).out.empty(); }, 5000));
  std::string why;
  {
    std::unique_ptr<NetnsLab> lab = NetnsLab::Create(1, &why);
    ASSERT_NE(lab, nullptr) << why;
    EXPECT_FALSE(NamespaceExists(stale));
    EXPECT_EQ(WaitExit(leftover, 5000), 128 + SIGKILL) << "the process left in it was not killed";
  }
  if (NamespaceExists(stale)) RunCommand({"ip", "netns", "delete", stale});
  ::kill(leftover, SIGKILL);
  WaitExit(leftover, 1000);
}

// ---------------------------------------------------------------------------------------------
// galimo across the lab: CURVE keys, a LIMO job, a cut link and a coordinator killed with -9.

constexpr int kHeartbeatMs = 200;
constexpr int kLivenessMs = 3 * kHeartbeatMs;  // the coordinator's default liveness: 3 heartbeats
constexpr int kWorkerPort = 5555;              // fixed: nothing else listens inside C
constexpr int kControlPort = 5556;
const std::string kControl = "tcp://127.0.0.1:" + std::to_string(kControlPort);

// APE, not the KITTI devkit error: 40 frames (about 40 m) hold no devkit segment of 100 m, and every
// fitness would be 0.
const char* const kJobYaml =
    "name: multihost\ndataset: demo\nsequences: [\"04\"]\n"
    "metric: ape_rmse\nfitness: inverse_mean_error\n"
    "ga:\n  population: 6\n  generations: 3\n  seed: 5\n  elitism: 1\n  seeds: [stock]\n"
    "evaluation:\n  task_timeout_s: 60\n  max_attempts: 5\n";

// The JSON a command printed, or {"errors": [...]} when it failed or printed no JSON.
json ParseReply(const CommandResult& r) {
  const json doc = json::parse(r.out, nullptr, false);
  if (r.exit_code != 0 || doc.is_discarded()) {
    return {{"errors", {"exit " + std::to_string(r.exit_code) + ": " + r.err + r.out}}};
  }
  return doc;
}

// Prints how long a phase of a test took (the machine is slow and shared: keep an eye on it).
class Stopwatch {
 public:
  void Lap(const std::string& what) {
    const auto now = std::chrono::steady_clock::now();
    std::cout << "[ multihost ] " << what << ": "
              << std::chrono::duration<double>(now - last_).count() << " s" << std::endl;
    last_ = now;
  }

 private:
  std::chrono::steady_clock::time_point last_ = std::chrono::steady_clock::now();
};

bool IsFinished(const json& status) {
  return status.contains("state") && (status["state"] == "done" || status["state"] == "failed" ||
                                      status["state"] == "cancelled");
}

// A sequence of 40 generated frames and its frontend cache, so workers run backends only.
struct DemoData {
  fs::path root, cache;
};

std::optional<DemoData> MakeData(const fs::path& dir, std::string* why) {
  DemoData data{dir / "data", dir / "cache"};
  const std::vector<std::vector<std::string>> steps = {
      {GALIMO_BINARY, "synth", "--scenario", "urban", "--sequence", "04", "--frames", "40", "--seed",
       "3", "--out", data.root.string()},
      {GALIMO_BINARY, "frontend", "--dataset", data.root.string(), "--sequence", "04", "--cache-dir",
       data.cache.string()}};
  for (const auto& step : steps) {
    const CommandResult r = RunCommand(step, 60000);
    if (r.exit_code != 0) {
      *why = "galimo " + step[1] + " exited with " + std::to_string(r.exit_code) + ": " + r.err;
      return std::nullopt;
    }
  }
  return data;
}

// Children of the root namespace, killed and reaped with the object.
class Children {
 public:
  ~Children() {
    for (pid_t pid : pids_) {
      ::kill(pid, SIGKILL);
      WaitExit(pid, 5000);
    }
  }
  pid_t Spawn(const std::vector<std::string>& argv, const std::string& log) {
    const pid_t pid = SpawnCommand(argv, log);
    if (pid > 0) pids_.push_back(pid);
    return pid;
  }

 private:
  std::vector<pid_t> pids_;
};

// The reference: the same job on a plain one-machine cluster (root namespace, 127.0.0.1, ports
// the OS chooses, no keys, one LIMO worker). Its `galimo results --json` document.
json ReferenceResults(const fs::path& dir, const DemoData& data, const fs::path& job_file) {
  fs::create_directories(dir);
  Children children;
  const fs::path endpoint_file = dir / "endpoints";
  const pid_t coordinator = children.Spawn(
      {GALIMO_BINARY, "coordinator", "--listen", "tcp://127.0.0.1:*", "--control",
       "tcp://127.0.0.1:*", "--endpoint-file", endpoint_file.string(), "--state-dir",
       (dir / "state").string(), "--heartbeat-ms", std::to_string(kHeartbeatMs)},
      (dir / "ref-coordinator.log").string());
  wire::CoordinatorEndpoints endpoints;
  if (!WaitFor([&] {
        StatusOr<wire::CoordinatorEndpoints> read = wire::ReadEndpointFile(endpoint_file);
        if (!read.ok() || read->pid != coordinator) return false;
        endpoints = *read;
        return true;
      }, 15000)) {
    return {{"errors", {"the reference coordinator published no endpoints"}}};
  }
  children.Spawn({GALIMO_BINARY, "worker", "--coordinator", endpoints.worker, "--dataset",
                  "demo=" + data.root.string(), "--cache-dir", data.cache.string(), "--evaluator",
                  "limo", "--id", "ref", "--heartbeat-ms", std::to_string(kHeartbeatMs)},
                 (dir / "ref-worker.log").string());
  auto control = [&](std::vector<std::string> argv) {
    argv.insert(argv.begin(), GALIMO_BINARY);
    for (const char* a : {"--json", "--control"}) argv.emplace_back(a);
    argv.push_back(endpoints.control);
    return ParseReply(RunCommand(argv, 10000));
  };
  const json submitted = control({"submit", job_file.string()});
  if (!submitted.contains("job")) return submitted;
  const std::string job = submitted["job"];
  json status;
  WaitFor([&] { return IsFinished(status = control({"status", job})); }, 60000, 200);
  if (!IsFinished(status)) return {{"errors", {"reference job unfinished: " + status.dump()}}};
  return control({"results", job});
}

// One TCP socket of /proc/net/tcp{,6}: addresses as "a.b.c.d:port" (IPv4-mapped IPv6 as IPv4).
constexpr int kListen = 0x0A;  // TCP state LISTEN in /proc/net/tcp

struct TcpSocket {
  std::string local, remote;
  int state = 0;  // kListen, 0x01 ESTABLISHED, ...
  std::string LocalHost() const { return local.substr(0, local.rfind(':')); }
  std::string RemoteHost() const { return remote.substr(0, remote.rfind(':')); }
};

std::string DecodeAddress(const std::string& hex_address) {
  const std::size_t colon = hex_address.find(':');
  const std::string host = hex_address.substr(0, colon);
  const int port = std::stoi(hex_address.substr(colon + 1), nullptr, 16);
  std::vector<std::uint32_t> words;  // 32-bit words as the kernel prints them (host order)
  for (std::size_t i = 0; i + 8 <= host.size(); i += 8) {
    words.push_back(static_cast<std::uint32_t>(std::stoul(host.substr(i, 8), nullptr, 16)));
  }
  const bool v4 = words.size() == 1 ||
                  (words.size() == 4 && words[0] == 0 && words[1] == 0 && words[2] == 0xFFFF0000u);
  if (!v4) return "[" + host + "]:" + std::to_string(port);
  const std::uint32_t a = words.back();  // little-endian host: first octet in the low byte
  return std::to_string(a & 0xFF) + "." + std::to_string((a >> 8) & 0xFF) + "." +
         std::to_string((a >> 16) & 0xFF) + "." + std::to_string(a >> 24) + ":" + std::to_string(port);
}

std::vector<TcpSocket> ParseProcNetTcp(const std::string& text) {
  std::vector<TcpSocket> sockets;
  std::stringstream lines(text);
  for (std::string line; std::getline(lines, line);) {
    std::stringstream fields(line);
    std::string slot, local, remote, state;
    fields >> slot >> local >> remote >> state;
    if (slot.empty() || slot.back() != ':' || remote.find(':') == std::string::npos) continue;
    sockets.push_back({DecodeAddress(local), DecodeAddress(remote), std::stoi(state, nullptr, 16)});
  }
  return sockets;
}

// The lab and the galimo processes in it: coordinator in C, worker i (id "w<i+1>") in W<i+1>.
class LabCluster {
 public:
  LabCluster(std::unique_ptr<NetnsLab> lab, fs::path dir, DemoData data)
      : lab_(std::move(lab)), dir_(std::move(dir)), data_(std::move(data)) {
    fs::create_directories(dir_);
  }

  // Keys of the coordinator, both workers and an admin (`galimo keygen`), the public ones the
  // coordinator trusts in a directory per role.
  bool MakeKeys(std::string* why) {
    for (const char* sub : {"coordinator", "w1", "w2", "admin", "worker-pubs", "admin-pubs"}) {
      fs::create_directories(keys() / sub);
    }
    for (const std::string name : {"coordinator", "w1", "w2", "admin"}) {
      const CommandResult r = RunCommand(
          {GALIMO_BINARY, "keygen", "--name", name, "--out", (keys() / name).string()}, 10000);
      if (r.exit_code != 0) {
        *why = "galimo keygen --name " + name + " exited with " + std::to_string(r.exit_code) +
               ": " + r.err + r.out;
        return false;
      }
    }
    std::error_code ec;
    for (const std::string name : {"w1", "w2"}) {
      fs::copy_file(keys() / name / (name + ".pub"), keys() / "worker-pubs" / (name + ".pub"), ec);
    }
    fs::copy_file(keys() / "admin" / "admin.pub", keys() / "admin-pubs" / "admin.pub", ec);
    return true;
  }

  NetnsLab& lab() { return *lab_; }
  fs::path keys() const { return dir_ / "keys"; }
  fs::path SecretKey(const std::string& name) const { return keys() / name / (name + ".key"); }
  fs::path PublicKey(const std::string& name) const { return keys() / name / (name + ".pub"); }
  fs::path Log(const std::string& name) const { return dir_ / (name + ".log"); }

  // Starts (or restarts, on the same state directory and ports) the coordinator; true once its
  // endpoint file names the new process and it answers `galimo status`.
  bool StartCoordinator() {
    const fs::path endpoint_file = dir_ / "endpoints";
    coordinator_ = lab_->Spawn(
        lab_->coordinator_ns(),
        {GALIMO_BINARY, "coordinator", "--listen", "tcp://0.0.0.0:" + std::to_string(kWorkerPort),
         "--control", kControl, "--state-dir", (dir_ / "state").string(), "--endpoint-file",
         endpoint_file.string(), "--secret-key", SecretKey("coordinator").string(),
         "--worker-keys", (keys() / "worker-pubs").string(), "--admin-keys",
         (keys() / "admin-pubs").string(), "--heartbeat-ms", std::to_string(kHeartbeatMs)},
        Log("coordinator").string());
    const pid_t pid = coordinator_;
    return WaitFor([&] {
      StatusOr<wire::CoordinatorEndpoints> read = wire::ReadEndpointFile(endpoint_file);
      return read.ok() && read->pid == pid && !Control({"status"}).contains("errors");
    }, 15000, 200);
  }

  pid_t StartWorker(int index) {
    const std::string id = "w" + std::to_string(index + 1);
    const std::string coordinator =
        "tcp://" + NetnsLab::CoordinatorAddress(index) + ":" + std::to_string(kWorkerPort);
    worker_endpoints_.push_back(coordinator);
    const pid_t pid = lab_->Spawn(
        lab_->worker_ns(index),
        {GALIMO_BINARY, "worker", "--coordinator", coordinator, "--coordinator-key",
         PublicKey("coordinator").string(), "--secret-key", SecretKey(id).string(), "--dataset",
         "demo=" + data_.root.string(), "--cache-dir", data_.cache.string(), "--evaluator", "limo",
         "--id", id, "--heartbeat-ms", std::to_string(kHeartbeatMs), "--reconnect-initial-ms",
         "100", "--reconnect-max-ms", "400"},
        Log(id).string());
    workers_.push_back(pid);
    return pid;
  }

  void KillCoordinator() { lab_->Kill(coordinator_, SIGKILL); }

  // A control command run inside C with the admin's key: its JSON reply or {"errors": [...]}.
  json Control(std::vector<std::string> argv) const {
    argv.insert(argv.begin(), GALIMO_BINARY);
    for (const std::string& a :
         {std::string("--json"), std::string("--control"), kControl, std::string("--secret-key"),
          SecretKey("admin").string(), std::string("--coordinator-key"),
          PublicKey("coordinator").string()}) {
      argv.push_back(a);
    }
    return ParseReply(lab_->Run(lab_->coordinator_ns(), argv, 10000));
  }

  std::optional<json> Worker(const std::string& id) const {
    const json doc = Control({"workers"});
    if (!doc.contains("workers")) return std::nullopt;
    for (const json& w : doc["workers"]) {
      if (w.value("id", "") == id) return w;
    }
    return std::nullopt;
  }

  bool Busy(const std::string& id) const {
    const std::optional<json> w = Worker(id);
    return w && w->value("state", "") == "busy";
  }
  bool BothBusy() const { return Busy("w1") && Busy("w2"); }

  // Traffic stays inside the lab: every TCP socket of the lab's processes is on the lab's links,
  // their namespaces route nothing but their links, the galimo processes live in their
  // namespaces, and no socket of the root namespace touches 10.77.0.0/16.
  void ExpectTrafficInsideLab() const {
    ExpectCoordinatorSockets();
    for (int i = 0; i < lab_->workers(); ++i) ExpectWorkerSockets(i);
    for (const TcpSocket& s : ParseProcNetTcp(ReadText("/proc/net/tcp"))) {
      EXPECT_NE(s.local.rfind("10.77.", 0), 0u) << "root namespace: " << s.local;
      EXPECT_NE(s.remote.rfind("10.77.", 0), 0u) << "root namespace: " << s.remote;
    }
    ExpectInNamespace(coordinator_, lab_->coordinator_ns());
    for (int i = 0; i < int(workers_.size()); ++i) ExpectInNamespace(workers_[i], lab_->worker_ns(i));
  }

 private:
  // In C: listeners on 0.0.0.0:PORT (workers) and 127.0.0.1:CPORT (control) only; connections
  // between the two ends of one link, or on loopback (the CLI); routes to the links only.
  void ExpectCoordinatorSockets() const {
    std::set<std::string> listeners;
    int on_link[2] = {0, 0};  // connections seen on each link (the checks saw something)
    for (const TcpSocket& s : Sockets(lab_->coordinator_ns())) {
      if (s.state == kListen) {
        listeners.insert(s.local);
        continue;
      }
      const std::string peer = s.RemoteHost(), local = s.LocalHost();
      const bool loopback = local == "127.0.0.1" && peer == "127.0.0.1";
      const bool link1 = local == "10.77.1.1" && peer == "10.77.1.2";
      const bool link2 = local == "10.77.2.1" && peer == "10.77.2.2";
      EXPECT_TRUE(loopback || link1 || link2) << "C: " << s.local << " <-> " << s.remote;
      on_link[0] += link1;
      on_link[1] += link2;
    }
    EXPECT_GT(on_link[0], 0) << "no connection of w1 in C";
    EXPECT_GT(on_link[1], 0) << "no connection of w2 in C";
    const std::set<std::string> expected = {"0.0.0.0:" + std::to_string(kWorkerPort),
                                            "127.0.0.1:" + std::to_string(kControlPort)};
    EXPECT_EQ(listeners, expected);
    ExpectRoutesOnly(lab_->coordinator_ns(), {"10.77.1.0/24", "10.77.2.0/24"});
  }

  // In W<i>: connections from 10.77.<i>.2 to 10.77.<i>.1:PORT only, no listener, one route.
  void ExpectWorkerSockets(int i) const {
    const std::string coordinator = NetnsLab::CoordinatorAddress(i) + ":" + std::to_string(kWorkerPort);
    const std::vector<TcpSocket> sockets = Sockets(lab_->worker_ns(i));
    EXPECT_FALSE(sockets.empty()) << "W" << i + 1 << " has no TCP socket";
    for (const TcpSocket& s : sockets) {
      EXPECT_NE(s.state, kListen) << "W" << i + 1 << " listens on " << s.local;
      EXPECT_EQ(s.remote, coordinator) << "W" << i + 1 << ": " << s.local << " <-> " << s.remote;
      EXPECT_EQ(s.LocalHost(), NetnsLab::WorkerAddress(i));
    }
    EXPECT_EQ(worker_endpoints_.at(i), "tcp://" + coordinator);
    ExpectRoutesOnly(lab_->worker_ns(i), {"10.77." + std::to_string(i + 1) + ".0/24"});
  }

  // The IPv4 routes of `ns` are exactly `prefixes` (no default route: nowhere else to go).
  void ExpectRoutesOnly(const std::string& ns, const std::set<std::string>& prefixes) const {
    std::stringstream lines(lab_->Run(ns, {"ip", "-4", "route", "show"}).out);
    std::set<std::string> routes;
    for (std::string line; std::getline(lines, line);) routes.insert(line.substr(0, line.find(' ')));
    EXPECT_EQ(routes, prefixes) << ns;
  }

  std::vector<TcpSocket> Sockets(const std::string& ns) const {
    // /proc/net is /proc/self/net: the sockets of the reading process's namespace.
    const CommandResult r = lab_->Run(ns, {"cat", "/proc/net/tcp", "/proc/net/tcp6"}, 5000);
    EXPECT_NE(r.out.find("local_address"), std::string::npos) << ns << ": " << r.err;
    return ParseProcNetTcp(r.out);
  }

  static void ExpectInNamespace(pid_t pid, const std::string& ns) {
    struct stat of_process {}, of_namespace {};
    const std::string process_ns = "/proc/" + std::to_string(pid) + "/ns/net";
    ASSERT_EQ(::stat(process_ns.c_str(), &of_process), 0) << "pid " << pid << " is gone";
    ASSERT_EQ(::stat(("/run/netns/" + ns).c_str(), &of_namespace), 0) << ns;
    EXPECT_EQ(of_process.st_ino, of_namespace.st_ino) << "pid " << pid << " is not inside " << ns;
  }

  std::unique_ptr<NetnsLab> lab_;
  fs::path dir_;
  DemoData data_;
  pid_t coordinator_ = -1;
  std::vector<pid_t> workers_;
  std::vector<std::string> worker_endpoints_;
};

// The reference run finished with a real history (a fitness above 0: equal histories then mean
// equal evaluations, not equal failures).
void ExpectUsableReference(const json& reference) {
  ASSERT_TRUE(reference.contains("history")) << reference.dump();
  ASSERT_EQ(reference["state"], "done");
  ASSERT_EQ(reference["history"].size(), 3u) << reference.dump();
  ASSERT_GT(reference["history"].back()["best_fitness"].get<double>(), 0) << reference.dump();
}

// Keys, the coordinator in C and a worker in each of W1 and W2, both admitted under their keys.
void StartLabCluster(LabCluster& cluster) {
  std::string why;
  ASSERT_TRUE(cluster.MakeKeys(&why)) << why;
  EXPECT_EQ(fs::status(cluster.SecretKey("w1")).permissions() & fs::perms::all,
            fs::perms::owner_read | fs::perms::owner_write);
  ASSERT_TRUE(cluster.StartCoordinator()) << "the coordinator in C did not come up";
  cluster.StartWorker(0);
  cluster.StartWorker(1);
  ASSERT_TRUE(WaitFor([&] { return cluster.Worker("w1") && cluster.Worker("w2"); }, 15000))
      << cluster.Control({"workers"}).dump();
  EXPECT_EQ(cluster.Worker("w1")->value("key", ""), "w1");
  EXPECT_EQ(cluster.Worker("w2")->value("key", ""), "w2");
}

// Cuts W1 off for 3 liveness windows while both workers are busy: the coordinator must notice
// (w1 no longer listed; its task goes to w2), and w1 must come back on its own once linked again.
void CutLinkOfW1(LabCluster& cluster) {
  ASSERT_TRUE(WaitFor([&] { return cluster.BothBusy(); }, 20000));
  const auto cut = std::chrono::steady_clock::now();
  ASSERT_TRUE(cluster.lab().LinkDown(0));
  EXPECT_TRUE(WaitFor([&] { return !cluster.Worker("w1"); }, 3 * kLivenessMs))
      << "the coordinator still lists w1 with its link down";
  std::this_thread::sleep_until(cut + std::chrono::milliseconds(3 * kLivenessMs));
  ASSERT_TRUE(cluster.lab().LinkUp(0));
  ASSERT_TRUE(WaitFor([&] { return cluster.BothBusy(); }, 20000))
      << "w1 did not come back: " << cluster.Control({"workers"}).dump();
}

// kill -9 of the coordinator, a restart on the same state directory and ports, the job's end.
void KillAndRestartCoordinator(LabCluster& cluster, const std::string& job) {
  cluster.KillCoordinator();
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ASSERT_TRUE(cluster.StartCoordinator()) << "the restarted coordinator did not come up";
  json status;
  ASSERT_TRUE(WaitFor([&] { return IsFinished(status = cluster.Control({"status", job})); },
                      60000, 200))
      << status.dump();
}

TEST(Multihost, CurveJobAcrossHostsSurvivesALinkCutAndACoordinatorRestart) {
  if (const std::string why = SkipReason(); !why.empty()) GTEST_SKIP() << why;
  TempDir dir;
  LogsOnFailure logs(dir.path());
  Stopwatch watch;
  std::string why;
  const std::optional<DemoData> data = MakeData(dir.path(), &why);
  ASSERT_TRUE(data) << why;
  const fs::path job_file = dir.path() / "job.yaml";
  WriteText(job_file, kJobYaml);
  watch.Lap("synth + frontend cache");
  const json reference = ReferenceResults(dir.path() / "reference", *data, job_file);
  ASSERT_NO_FATAL_FAILURE(ExpectUsableReference(reference));
  watch.Lap("reference run (root namespace, 127.0.0.1, one worker)");

  std::unique_ptr<NetnsLab> lab = NetnsLab::Create(2, &why);
  ASSERT_NE(lab, nullptr) << why;
  LabCluster cluster(std::move(lab), dir.path() / "lab", *data);
  ASSERT_NO_FATAL_FAILURE(StartLabCluster(cluster));
  const json submitted = cluster.Control({"submit", job_file.string()});
  ASSERT_TRUE(submitted.contains("job")) << submitted.dump();
  const std::string job = submitted["job"];
  watch.Lap("lab, keys, coordinator and workers up, job submitted");
  ASSERT_NO_FATAL_FAILURE(CutLinkOfW1(cluster));
  cluster.ExpectTrafficInsideLab();
  watch.Lap("both busy, link of w1 cut for 3 liveness windows, both busy again");
  ASSERT_NO_FATAL_FAILURE(KillAndRestartCoordinator(cluster, job));
  watch.Lap("coordinator killed -9, restarted, job done");

  const json results = cluster.Control({"results", job});
  ASSERT_TRUE(results.contains("history")) << results.dump();
  std::cout << "[ multihost ] evaluations: " << results["evaluations"].dump() << std::endl;
  EXPECT_EQ(results["state"], "done");
  EXPECT_EQ(results["history"], reference["history"]);
  EXPECT_EQ(results["best"]["chromosome"], reference["best"]["chromosome"]);
  EXPECT_EQ(results["evaluations"]["failed"], 0);
  EXPECT_EQ(results["evaluations"]["unique"], reference["evaluations"]["unique"]);
  EXPECT_GT(CountOccurrences(ReadText(cluster.Log("w1")), "evaluated task"), 0);
  EXPECT_GT(CountOccurrences(ReadText(cluster.Log("w2")), "evaluated task"), 0);
  cluster.ExpectTrafficInsideLab();
}

}  // namespace
}  // namespace galimo::testing
