#pragma once
// Runs a command to its end for the tests that drive system tools (ip, the Slurm daemons and
// clients): its stdout and stderr apart, a deadline, and a child that dies with the test process.

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/prctl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdlib>
#include <functional>
#include <sstream>
#include <string>
#include <vector>

#include "tests/common/test_process.hpp"

namespace galimo::testing {

// What a command run to its end printed and returned.
struct CommandResult {
  int exit_code = -1;  // its exit status; 128 + signal if killed; -1 if not started or timed out
  std::string out;     // its standard output
  std::string err;     // its standard error
};

// A program's path: PATH first, then the usual places (a test's PATH may lack /usr/sbin); "" when
// it is nowhere.
inline std::string FindProgram(const std::string& name) {
  std::vector<std::string> dirs;
  if (const char* path = std::getenv("PATH")) {
    std::stringstream s(path);
    for (std::string dir; std::getline(s, dir, ':');) dirs.push_back(dir);
  }
  for (const char* dir : {"/usr/sbin", "/sbin", "/usr/bin", "/bin"}) dirs.emplace_back(dir);
  for (const std::string& dir : dirs) {
    const std::string candidate = dir + "/" + name;
    if (!dir.empty() && ::access(candidate.c_str(), X_OK) == 0) return candidate;
  }
  return "";
}

// In a forked child before exec: die with the test process (even a kill -9 of it), stdin empty.
inline void DieWithParent(pid_t parent) {
  ::prctl(PR_SET_PDEATHSIG, SIGKILL);
  if (::getppid() != parent) std::_Exit(127);  // the parent died before prctl
  const int null_fd = ::open("/dev/null", O_RDONLY);
  if (null_fd >= 0) ::dup2(null_fd, 0);
}

// execvp(argv) in a child; exit 127 if it cannot start.
[[noreturn]] inline void ExecArgv(const std::vector<std::string>& argv) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  ::execvp(args[0], args.data());
  std::_Exit(127);
}

// Reads both pipes until both are closed or the deadline passes. False on timeout.
inline bool DrainPipes(int out_fd, int err_fd, std::chrono::steady_clock::time_point deadline,
                       CommandResult* result) {
  pollfd fds[2] = {{out_fd, POLLIN, 0}, {err_fd, POLLIN, 0}};
  std::string* sinks[2] = {&result->out, &result->err};
  int open_count = 2;
  char buffer[4096];
  while (open_count > 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    const int ready = ::poll(fds, 2, static_cast<int>(left.count()));
    if (ready < 0 && errno == EINTR) continue;
    if (ready < 0) return false;
    for (int i = 0; i < 2; ++i) {
      if (fds[i].fd < 0 || fds[i].revents == 0) continue;
      const ssize_t n = ::read(fds[i].fd, buffer, sizeof buffer);
      if (n > 0) {
        sinks[i]->append(buffer, static_cast<std::size_t>(n));
      } else if (n == 0 || errno != EINTR) {
        fds[i].fd = -1;  // poll ignores negative descriptors
        --open_count;
      }
    }
  }
  return true;
}

// Runs argv (argv[0] looked up in PATH) and waits for it, at most `timeout_ms` (then it is
// killed and exit_code is -1). `in_child` runs in the child before exec (environment changes).
inline CommandResult RunChild(const std::vector<std::string>& argv, int timeout_ms,
                              const std::function<void()>& in_child = {}) {
  CommandResult result;
  int out_pipe[2], err_pipe[2];
  if (::pipe2(out_pipe, O_CLOEXEC) != 0) return result;
  if (::pipe2(err_pipe, O_CLOEXEC) != 0) {
    ::close(out_pipe[0]);
    ::close(out_pipe[1]);
    return result;
  }
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    DieWithParent(parent);
    if (in_child) in_child();
    ::dup2(out_pipe[1], 1);
    ::dup2(err_pipe[1], 2);
    ExecArgv(argv);
  }
  ::close(out_pipe[1]);
  ::close(err_pipe[1]);
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::milliseconds(timeout_ms);
  const bool drained = pid > 0 && DrainPipes(out_pipe[0], err_pipe[0], deadline, &result);
  ::close(out_pipe[0]);
  ::close(err_pipe[0]);
  if (pid < 0) return result;
  const int left_ms = static_cast<int>(std::chrono::duration_cast<std::chrono::milliseconds>(
                                           deadline - std::chrono::steady_clock::now()).count());
  // Both pipes closed: the command is ending, give it a moment even at the deadline.
  const int code = drained ? WaitExit(pid, std::max(left_ms, 1000)) : -1;
  if (code < 0) {
    ::kill(pid, SIGKILL);
    WaitExit(pid, 5000);
  }
  result.exit_code = code;
  return result;
}

// "`argv` exited with N: stderr stdout", for failure messages.
inline std::string Describe(const std::vector<std::string>& argv, const CommandResult& r) {
  std::string text;
  for (const std::string& a : argv) text += (text.empty() ? "" : " ") + a;
  return "`" + text + "` exited with " + std::to_string(r.exit_code) + ": " + r.err + r.out;
}

}  // namespace galimo::testing
