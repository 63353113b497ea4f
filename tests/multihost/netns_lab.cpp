#include "tests/multihost/netns_lab.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <filesystem>
#include <sstream>
#include <thread>

namespace galimo::testing {
namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kPrefix = "glm-";
constexpr const char* kNetnsDir = "/run/netns";  // where `ip netns add` mounts the namespaces

// The pid a lab namespace name carries ("glm-<pid>-..."), or -1 if the name is not one.
pid_t OwnerPid(const std::string& name) {
  if (name.rfind(kPrefix, 0) != 0) return -1;
  const std::size_t start = std::string(kPrefix).size();
  const std::size_t dash = name.find('-', start);
  if (dash == std::string::npos || dash == start) return -1;
  const std::string digits = name.substr(start, dash - start);
  if (!std::all_of(digits.begin(), digits.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return -1;
  }
  return static_cast<pid_t>(std::stol(digits));
}

// Kills (SIGKILL) every process still inside namespace `ns` (not our children: not reaped here).
void KillProcessesIn(const std::string& ip, const std::string& ns) {
  const CommandResult pids = RunCommand({ip, "netns", "pids", ns}, 10000);
  std::stringstream s(pids.out);
  for (long pid = 0; s >> pid;) {
    if (pid > 1 && pid != ::getpid()) ::kill(static_cast<pid_t>(pid), SIGKILL);
  }
}

// Removes the lab namespaces of test processes that no longer run (or of this process: a lab of
// it whose deletion failed), with whatever still runs inside them.
void RemoveStaleNamespaces(const std::string& ip) {
  std::error_code ec;
  if (!std::filesystem::is_directory(kNetnsDir, ec)) return;
  for (const auto& entry : std::filesystem::directory_iterator(kNetnsDir, ec)) {
    const std::string name = entry.path().filename().string();
    const pid_t owner = OwnerPid(name);
    if (owner <= 0) continue;
    const bool owner_gone = ::kill(owner, 0) != 0 && errno == ESRCH;
    if (!owner_gone && owner != ::getpid()) continue;
    KillProcessesIn(ip, name);
    RunCommand({ip, "netns", "delete", name}, 10000);
  }
}

// "<head><n>" by appends: GCC 12 warns (-Wrestrict, falsely) on "literal" + std::string.
std::string Numbered(const char* head, int n, const char* tail = "") {
  std::string name = head;
  name += std::to_string(n);
  name += tail;
  return name;
}

// The veth ends of link w (0-based): C's and the worker's.
std::string CoordinatorDevice(int w) { return Numbered("c-w", w + 1); }
std::string WorkerDevice(int w) { return Numbered("w", w + 1, "-c"); }

}  // namespace

CommandResult RunCommand(const std::vector<std::string>& argv, int timeout_ms) {
  return RunChild(argv, timeout_ms);
}

pid_t SpawnCommand(const std::vector<std::string>& argv, const std::string& log_path) {
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    DieWithParent(parent);
    const int log = ::open(log_path.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (log < 0) std::_Exit(127);
    ::dup2(log, 1);
    ::dup2(log, 2);
    ExecArgv(argv);
  }
  return pid;
}

bool NetnsLab::Available(std::string* why) {
  if (::geteuid() != 0) {
    *why = "network namespaces need root (this test runs as uid " + std::to_string(::geteuid()) + ")";
    return false;
  }
  const std::string ip = FindProgram("ip");
  if (ip.empty()) {
    *why = "no `ip` binary (iproute2) in PATH, /usr/sbin, /sbin, /usr/bin or /bin";
    return false;
  }
  const std::string probe = std::string(kPrefix) + std::to_string(::getpid()) + "-probe";
  const CommandResult added = RunCommand({ip, "netns", "add", probe}, 10000);
  if (added.exit_code != 0) {
    *why = Describe({ip, "netns", "add", probe}, added);
    return false;
  }
  RunCommand({ip, "netns", "delete", probe}, 10000);
  return true;
}

std::unique_ptr<NetnsLab> NetnsLab::Create(int workers, std::string* why) {
  if (workers < 1 || workers > 9) {
    *why = "workers must be in [1, 9], got " + std::to_string(workers);
    return nullptr;
  }
  const std::string ip = FindProgram("ip");
  if (ip.empty()) {
    *why = "no `ip` binary";
    return nullptr;
  }
  RemoveStaleNamespaces(ip);
  std::unique_ptr<NetnsLab> lab(new NetnsLab(ip));
  if (!lab->Build(workers, why)) return nullptr;  // the destructor removes what was made
  return lab;
}

bool NetnsLab::Ip(const std::vector<std::string>& args, std::string* why) const {
  std::vector<std::string> argv = {ip_};
  argv.insert(argv.end(), args.begin(), args.end());
  const CommandResult r = RunCommand(argv, 10000);
  if (r.exit_code == 0) return true;
  *why = Describe(argv, r);
  return false;
}

// Namespaces first (each `lo` up), then one veth pair per worker with both ends created inside
// their namespaces (never visible in the root namespace), addressed, and up.
bool NetnsLab::Build(int workers, std::string* why) {
  const std::string stem = std::string(kPrefix) + std::to_string(::getpid()) + "-";
  for (int i = 0; i <= workers; ++i) {
    const std::string ns = stem + (i == 0 ? std::string("c") : Numbered("w", i));
    if (!Ip({"netns", "add", ns}, why)) return false;
    namespaces_.push_back(ns);
    if (!Ip({"-n", ns, "link", "set", "lo", "up"}, why)) return false;
  }
  for (int w = 0; w < workers; ++w) {
    const std::string c_dev = CoordinatorDevice(w), w_dev = WorkerDevice(w);
    const std::string& c_ns = coordinator_ns();
    const std::string& w_ns = worker_ns(w);
    if (!Ip({"link", "add", c_dev, "netns", c_ns, "type", "veth", "peer", "name", w_dev, "netns",
             w_ns}, why) ||
        !Ip({"-n", c_ns, "addr", "add", CoordinatorAddress(w) + "/24", "dev", c_dev}, why) ||
        !Ip({"-n", w_ns, "addr", "add", WorkerAddress(w) + "/24", "dev", w_dev}, why) ||
        !Ip({"-n", c_ns, "link", "set", c_dev, "up"}, why) ||
        !Ip({"-n", w_ns, "link", "set", w_dev, "up"}, why)) {
      return false;
    }
  }
  return true;
}

NetnsLab::~NetnsLab() {
  for (pid_t pid : children_) {
    ::kill(pid, SIGKILL);
    WaitExit(pid, 5000);
  }
  children_.clear();
  for (const std::string& ns : namespaces_) {
    KillProcessesIn(ip_, ns);  // anything a child left behind
    RunCommand({ip_, "netns", "delete", ns}, 10000);
  }
}

std::string NetnsLab::CoordinatorAddress(int worker_index) {
  return "10.77." + std::to_string(worker_index + 1) + ".1";
}

std::string NetnsLab::WorkerAddress(int worker_index) {
  return "10.77." + std::to_string(worker_index + 1) + ".2";
}

pid_t NetnsLab::Spawn(const std::string& ns, const std::vector<std::string>& argv,
                      const std::string& log_path) {
  std::vector<std::string> full = {ip_, "netns", "exec", ns};
  full.insert(full.end(), argv.begin(), argv.end());
  const pid_t pid = SpawnCommand(full, log_path);
  if (pid > 0) children_.push_back(pid);
  return pid;
}

void NetnsLab::Kill(pid_t pid, int signal) {
  if (std::find(children_.begin(), children_.end(), pid) == children_.end()) return;
  ::kill(pid, signal);
  if (signal != SIGKILL) return;
  WaitExit(pid, 5000);
  children_.erase(std::remove(children_.begin(), children_.end(), pid), children_.end());
}

CommandResult NetnsLab::Run(const std::string& ns, const std::vector<std::string>& argv,
                            int timeout_ms) const {
  std::vector<std::string> full = {ip_, "netns", "exec", ns};
  full.insert(full.end(), argv.begin(), argv.end());
  return RunCommand(full, timeout_ms);
}

bool NetnsLab::SetWorkerLink(int worker_index, const char* state) {
  std::string why;
  return Ip({"-n", worker_ns(worker_index), "link", "set", WorkerDevice(worker_index), state}, &why);
}

bool NetnsLab::LinkDown(int worker_index) { return SetWorkerLink(worker_index, "down"); }
bool NetnsLab::LinkUp(int worker_index) { return SetWorkerLink(worker_index, "up"); }

}  // namespace galimo::testing
