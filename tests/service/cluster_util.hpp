#pragma once
// A cluster of real `galimo coordinator` and `galimo worker` processes on 127.0.0.1 for the service
// tests: ports the OS chooses (from the coordinator's endpoint file), short heartbeats (200 ms,
// dead after 600 ms), optionally CURVE keys made with `galimo keygen`. The destructor kills every
// process it started and removes its directory.

#include <algorithm>
#include <cstdlib>
#include <filesystem>
#include <set>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "cli/control_client.hpp"
#include "proto/curve_keys.hpp"
#include "proto/endpoint_file.hpp"
#include "tests/service/service_test_util.hpp"

namespace galimo::testing {

constexpr int kHeartbeatMs = 200;  // dead after 600 ms: short, yet safe on a loaded CI machine

class Cluster {
 public:
  explicit Cluster(const std::string& name)
      : dir_(std::filesystem::temp_directory_path() /
             ("galimo-cluster-" + name + "-" + std::to_string(::getpid()))) {
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
  }
  ~Cluster() {
    for (pid_t pid : pids_) {
      ::kill(pid, SIGCONT);
      ::kill(pid, SIGKILL);
      WaitExit(pid, 2000);
    }
    std::filesystem::remove_all(dir_);
  }
  Cluster(const Cluster&) = delete;
  Cluster& operator=(const Cluster&) = delete;

  // CURVE from now on: a coordinator key, an admin key for this test's control calls, a reader
  // key, and a key for each of `workers` (the coordinator reads the admitted keys when it starts).
  // Call before StartCoordinator.
  void UseKeys(const std::vector<std::string>& workers) {
    keys_ = true;
    for (const char* sub : {"secret", "workers", "admins", "readers"}) {
      std::filesystem::create_directories(dir_ / "keys" / sub);
    }
    MakeKey("coordinator", "secret");
    MakeKey("admin", "admins");
    MakeKey("reader", "readers");
    for (const std::string& worker : workers) MakeKey(worker, "workers");
  }

  // Writes NAME.key into keys/secret and NAME.pub into keys/<admitted>; returns the .key path.
  std::string MakeKey(const std::string& name, const std::string& admitted) {
    const StatusOr<wire::CurveKey> key = wire::GenerateCurveKey(name);
    EXPECT_TRUE(key.ok()) << key.message();
    const std::filesystem::path secret = dir_ / "keys" / "secret";
    EXPECT_TRUE(wire::WriteCurveKey(secret, *key).ok());
    std::filesystem::rename(secret / (name + ".pub"), dir_ / "keys" / admitted / (name + ".pub"));
    return (secret / (name + ".key")).string();
  }
  std::string SecretKey(const std::string& name) const {
    return (dir_ / "keys" / "secret" / (name + ".key")).string();
  }
  std::string CoordinatorPublicKey() const { return public_key_; }

  // The first start binds ports the OS chooses and reads them from the endpoint file; a restart
  // binds the same ones again, as a restarted coordinator does.
  pid_t StartCoordinator(std::vector<std::string> extra = {}) {
    const std::string endpoint_file = (dir_ / "endpoints").string();
    const bool first = workers_.empty();
    std::vector<std::string> args = {
        GALIMO_BINARY, "coordinator", "--listen", first ? "tcp://127.0.0.1:*" : workers_,
        "--control", first ? "tcp://127.0.0.1:*" : control_.endpoint, "--endpoint-file",
        endpoint_file, "--state-dir", state_dir(), "--heartbeat-ms", std::to_string(kHeartbeatMs)};
    if (keys_) {
      for (const std::string& a :
           {std::string("--secret-key"), SecretKey("coordinator"), std::string("--worker-keys"),
            (dir_ / "keys" / "workers").string(), std::string("--admin-keys"),
            (dir_ / "keys" / "admins").string(), std::string("--client-keys"),
            (dir_ / "keys" / "readers").string()}) {
        args.push_back(a);
      }
    }
    args.insert(args.end(), extra.begin(), extra.end());
    coordinator_ = Start(args, "coordinator");
    const pid_t pid = coordinator_;
    EXPECT_TRUE(WaitFor(
        [&] {
          const StatusOr<wire::CoordinatorEndpoints> published = wire::ReadEndpointFile(endpoint_file);
          if (!published.ok() || published->pid != pid) return false;
          workers_ = published->worker;
          public_key_ = published->public_key;
          control_ = ClientAs(keys_ ? "admin" : "");
          return true;
        },
        10000));
    EXPECT_TRUE(WaitFor([this] { return Status(control_, "").contains("jobs"); }, 10000));
    return coordinator_;
  }

  // A control target with `key`'s secret key ("" for no key).
  cli::ResolvedControl ClientAs(const std::string& key) const {
    const StatusOr<wire::CoordinatorEndpoints> published =
        wire::ReadEndpointFile(dir_ / "endpoints");
    cli::ResolvedControl target{published.ok() ? published->control : "", std::nullopt};
    if (!key.empty()) {
      target.keys = wire::CurveClientKeys{*wire::ReadSecretKey(SecretKey(key)), public_key_};
    }
    return target;
  }

  pid_t StartWorker(const std::string& id, int delay_ms, const std::string& dataset = kTestDataset,
                    std::vector<std::string> extra = {}) {
    return StartWorkerWith(id, {"--dataset", dataset, "--evaluator", "analytic:" + std::to_string(delay_ms)},
                           extra);
  }

  // A worker with its own key (when the cluster uses keys) and the given evaluator arguments.
  pid_t StartWorkerWith(const std::string& id, const std::vector<std::string>& evaluator,
                        std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {GALIMO_BINARY, "worker", "--coordinator", workers_, "--id", id,
                                     "--heartbeat-ms", std::to_string(kHeartbeatMs),
                                     "--reconnect-initial-ms", "100", "--reconnect-max-ms", "400"};
    args.insert(args.end(), evaluator.begin(), evaluator.end());
    if (keys_) {
      const std::string key = SecretKey(id);
      EXPECT_TRUE(std::filesystem::exists(key)) << "no key for worker " << id << ": list it in UseKeys";
      const std::string coordinator_pub = (dir_ / "keys" / "coordinator.pub").string();
      if (!std::filesystem::exists(coordinator_pub)) {
        std::ofstream(coordinator_pub) << "name=coordinator\npublic=" << public_key_ << '\n';
      }
      for (const std::string& a : {std::string("--secret-key"), key,
                                   std::string("--coordinator-key"), coordinator_pub}) {
        args.push_back(a);
      }
    }
    args.insert(args.end(), extra.begin(), extra.end());
    return Start(args, id);
  }

  pid_t Start(const std::vector<std::string>& args, const std::string& log) {
    const pid_t pid = Spawn(args, Log(log));
    pids_.push_back(pid);
    return pid;
  }

  // Kills with a signal and reaps (SIGKILL) or just signals (others).
  void Signal(pid_t pid, int signal) {
    ::kill(pid, signal);
    if (signal == SIGKILL) WaitExit(pid, 5000);
  }

  json WaitDone(const std::string& job, int timeout_ms = 45000) {
    json status;
    WaitFor([&] { return IsFinished(status = Status(control_, job)); }, timeout_ms);
    return status;
  }

  bool WorkerBusy(const std::string& id) {
    const json doc = Workers(control_);
    if (!doc.contains("workers")) return false;
    for (const json& w : doc["workers"]) {
      if (w["id"] == id && w["state"] == "busy") return true;
    }
    return false;
  }

  // True once the coordinator lists every one of `ids` (a worker started is not yet one joined:
  // on a loaded machine its start can take longer than a short job).
  bool WaitJoined(const std::vector<std::string>& ids, int timeout_ms = 30000) {
    return WaitFor([&] {
      const json doc = Workers(control_);
      if (!doc.contains("workers")) return false;
      std::set<std::string> joined;
      for (const json& w : doc["workers"]) joined.insert(w["id"].get<std::string>());
      return std::all_of(ids.begin(), ids.end(),
                         [&](const std::string& id) { return joined.count(id) > 0; });
    }, timeout_ms);
  }

  int Evaluations(const std::string& worker) {
    return CountOccurrences(ReadText(Log(worker)), "evaluated task");
  }

  std::string Log(const std::string& name) const { return (dir_ / (name + ".log")).string(); }
  std::string state_dir() const { return (dir_ / "state").string(); }
  const std::string& workers() const { return workers_; }
  const cli::ResolvedControl& control() const { return control_; }
  const std::filesystem::path& dir() const { return dir_; }
  pid_t coordinator() const { return coordinator_; }

 private:
  std::filesystem::path dir_;
  bool keys_ = false;
  std::string workers_, public_key_;
  cli::ResolvedControl control_;
  std::vector<pid_t> pids_;
  pid_t coordinator_ = 0;
};

}  // namespace galimo::testing
