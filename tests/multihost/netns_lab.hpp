#pragma once
// NetnsLab: several "hosts" on one machine for multi-host tests, as Linux network namespaces made
// by the test (root only). One coordinator host C and N worker hosts W1..WN; worker i is joined to
// C by its own veth pair:
//
//     C: c-w<i> 10.77.<i>.1/24  <-- veth -->  W<i>: w<i>-c 10.77.<i>.2/24      (i = 1..N)
//
// plus `lo` up in every namespace. Nothing else: no default route, no forwarding, no address in
// the root namespace, so a process in a lab namespace reaches only the lab's addresses (W1 and W2
// do not even reach each other). Both veth ends are created directly inside their namespaces and
// disappear with them.
//
// Names are "glm-<pid>-c", "glm-<pid>-w<i>" (pid of the test process); at creation, namespaces
// with the "glm-" prefix left by a test process that no longer runs (killed before its destructor)
// are removed, the processes still inside them killed first. Children get SIGKILL when the test
// process dies (PR_SET_PDEATHSIG), and the destructor kills and reaps every child it started and
// deletes the namespaces, whatever happened in between. One lab per process at a time.

#include <sys/types.h>

#include <memory>
#include <string>
#include <vector>

#include "tests/common/run_command.hpp"
#include "tests/common/test_process.hpp"

namespace galimo::testing {

// Runs argv (argv[0] looked up in PATH) with stdin from /dev/null and waits for it, at most
// timeout_ms (then it is killed and exit_code is -1).
CommandResult RunCommand(const std::vector<std::string>& argv, int timeout_ms = 30000);

// Starts argv (argv[0] looked up in PATH) in the background, stdin from /dev/null, stdout and
// stderr appended to log_path. Returns its pid (-1 if fork failed). The caller reaps it.
pid_t SpawnCommand(const std::vector<std::string>& argv, const std::string& log_path);

class NetnsLab {
 public:
  // True when a lab can be made here: running as root, an `ip` binary, and `ip netns add` works
  // (checked by adding and deleting a probe namespace). Otherwise false with the reason in *why.
  static bool Available(std::string* why);

  // Makes the namespaces, veths and addresses for `workers` worker hosts, in [1, 9]. Null, with
  // the failing command and its output in *why, if any step fails (what was made is removed).
  static std::unique_ptr<NetnsLab> Create(int workers, std::string* why);

  ~NetnsLab();
  NetnsLab(const NetnsLab&) = delete;
  NetnsLab& operator=(const NetnsLab&) = delete;

  // Namespace names.
  const std::string& coordinator_ns() const { return namespaces_.front(); }
  const std::string& worker_ns(int worker_index) const { return namespaces_.at(worker_index + 1); }
  const std::vector<std::string>& namespaces() const { return namespaces_; }
  int workers() const { return static_cast<int>(namespaces_.size()) - 1; }

  // Addresses of the link of worker `worker_index` (0-based): C's end "10.77.<i+1>.1" and the
  // worker's end "10.77.<i+1>.2".
  static std::string CoordinatorAddress(int worker_index);
  static std::string WorkerAddress(int worker_index);

  // Starts argv inside namespace `ns` (`ip netns exec NS argv...`, which execs argv in place, so
  // the pid is the process's own), stdout and stderr appended to log_path. Returns the pid, or -1.
  pid_t Spawn(const std::string& ns, const std::vector<std::string>& argv,
              const std::string& log_path);

  // Sends `signal` to a child started by Spawn; SIGKILL also waits for it and reaps it.
  void Kill(pid_t pid, int signal);

  // Runs argv inside namespace `ns` to its end (see RunCommand).
  CommandResult Run(const std::string& ns, const std::vector<std::string>& argv,
                    int timeout_ms = 30000) const;

  // Sets the worker's end of its link down / up (`ip link set w<i>-c down|up` in W<i>): while
  // down, nothing passes either way and the worker has no route to C. True on success.
  bool LinkDown(int worker_index);
  bool LinkUp(int worker_index);

 private:
  explicit NetnsLab(std::string ip) : ip_(std::move(ip)) {}
  bool Build(int workers, std::string* why);
  bool Ip(const std::vector<std::string>& args, std::string* why) const;
  bool SetWorkerLink(int worker_index, const char* state);

  std::string ip_;                      // absolute path of the `ip` binary
  std::vector<std::string> namespaces_;  // C first, then W1..WN; only those really made
  std::vector<pid_t> children_;         // started by Spawn and not reaped yet
};

}  // namespace galimo::testing
