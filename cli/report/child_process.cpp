#include "cli/report/child_process.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <spawn.h>
#include <sys/resource.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cassert>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>

extern char** environ;

namespace galimo::report {
namespace {

// A file descriptor closed when it goes out of scope.
class Fd {
 public:
  Fd() = default;
  explicit Fd(int fd) : fd_(fd) {}
  Fd(const Fd&) = delete;
  Fd& operator=(const Fd&) = delete;
  Fd& operator=(Fd&& other) noexcept {
    if (this != &other) {
      Close();
      fd_ = other.fd_;
      other.fd_ = -1;
    }
    return *this;
  }
  ~Fd() { Close(); }
  int get() const { return fd_; }
  void Close() {
    if (fd_ >= 0) ::close(fd_);
    fd_ = -1;
  }

 private:
  int fd_ = -1;
};

Status Errno(const std::string& what) { return Status::Error(what + ": " + std::strerror(errno)); }

// The three channels of the child; the parent keeps [0] of `in` and [0] of `out`, `err`.
// stdin is a socket pair, not a pipe, so writing after the child exited gives EPIPE without
// SIGPIPE (send with MSG_NOSIGNAL) and never kills this process.
struct Channels {
  Fd in_parent, in_child, out_parent, out_child, err_parent, err_child;
};

Status OpenChannels(Channels* c) {
  int in[2], out[2], err[2];
  if (::socketpair(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0, in) != 0) return Errno("socketpair");
  c->in_parent = Fd(in[0]);
  c->in_child = Fd(in[1]);
  if (::pipe2(out, O_CLOEXEC) != 0) return Errno("pipe");
  c->out_parent = Fd(out[0]);
  c->out_child = Fd(out[1]);
  if (::pipe2(err, O_CLOEXEC) != 0) return Errno("pipe");
  c->err_parent = Fd(err[0]);
  c->err_child = Fd(err[1]);
  for (int fd : {c->in_parent.get(), c->out_parent.get(), c->err_parent.get()}) {
    ::fcntl(fd, F_SETFL, ::fcntl(fd, F_GETFL) | O_NONBLOCK);
  }
  return Status::Ok();
}

StatusOr<pid_t> Spawn(const std::vector<std::string>& argv, const Channels& c) {
  posix_spawn_file_actions_t actions;
  posix_spawn_file_actions_init(&actions);
  posix_spawn_file_actions_adddup2(&actions, c.in_child.get(), 0);
  posix_spawn_file_actions_adddup2(&actions, c.out_child.get(), 1);
  posix_spawn_file_actions_adddup2(&actions, c.err_child.get(), 2);
  std::vector<char*> args;
  for (const std::string& arg : argv) args.push_back(const_cast<char*>(arg.c_str()));
  args.push_back(nullptr);
  pid_t pid = -1;
  const int rc = ::posix_spawnp(&pid, args[0], &actions, nullptr, args.data(), environ);
  posix_spawn_file_actions_destroy(&actions);
  if (rc != 0) return Status::Error("cannot start '" + argv[0] + "': " + std::strerror(rc));
  return pid;
}

// Reads what is there from `fd` into `sink`; closes it at end of file.
void Drain(Fd* fd, std::string* sink) {
  char buffer[65536];
  for (;;) {
    const ssize_t n = ::read(fd->get(), buffer, sizeof buffer);
    if (n > 0) { sink->append(buffer, size_t(n)); continue; }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    fd->Close();  // end of file, or an error: the child is done with it
    return;
  }
}

// Writes as much of `input` from `*written` on as the socket takes; closes it when all is sent
// or the child closed its end.
void Feed(Fd* fd, std::string_view input, size_t* written) {
  while (*written < input.size()) {
    const ssize_t n = ::send(fd->get(), input.data() + *written, input.size() - *written,
                             MSG_NOSIGNAL | MSG_DONTWAIT);
    if (n > 0) { *written += size_t(n); continue; }
    if (n < 0 && errno == EINTR) continue;
    if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) return;
    break;  // EPIPE and the like: the child does not read any more
  }
  fd->Close();
}

int ExitCode(int wait_status) {
  if (WIFEXITED(wait_status)) return WEXITSTATUS(wait_status);
  if (WIFSIGNALED(wait_status)) return 128 + WTERMSIG(wait_status);
  return -1;
}

// Feeds stdin and drains stdout and stderr until both are closed or the deadline passes.
bool Exchange(Channels* c, std::string_view input, ChildResult* result, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::duration<double>(timeout_s);
  size_t written = 0;
  while (c->out_parent.get() >= 0 || c->err_parent.get() >= 0) {
    const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
        deadline - std::chrono::steady_clock::now());
    if (left.count() <= 0) return false;
    pollfd fds[3] = {{c->in_parent.get(), POLLOUT, 0},
                     {c->out_parent.get(), POLLIN, 0},
                     {c->err_parent.get(), POLLIN, 0}};
    if (::poll(fds, 3, int(std::min<long long>(left.count() + 1, 1000))) < 0 && errno != EINTR) {
      return false;
    }
    if (fds[0].revents) Feed(&c->in_parent, input, &written);
    if (fds[1].revents) Drain(&c->out_parent, &result->out);
    if (fds[2].revents) Drain(&c->err_parent, &result->err);
  }
  return true;
}

}  // namespace

StatusOr<ChildResult> RunChild(const std::vector<std::string>& argv, std::string_view input,
                               double timeout_s) {
  assert(!argv.empty() && timeout_s > 0);
  const auto start = std::chrono::steady_clock::now();
  Channels channels;
  if (Status status = OpenChannels(&channels); !status.ok()) return status;
  StatusOr<pid_t> pid = Spawn(argv, channels);
  if (!pid.ok()) return pid.status();
  channels.in_child.Close();  // the child holds its own copies now
  channels.out_child.Close();
  channels.err_child.Close();
  if (input.empty()) channels.in_parent.Close();
  ChildResult result;
  const bool finished = Exchange(&channels, input, &result, timeout_s);
  if (!finished) ::kill(*pid, SIGKILL);
  int wait_status = 0;
  rusage usage{};
  while (::wait4(*pid, &wait_status, 0, &usage) < 0 && errno == EINTR) {
  }
  if (!finished) {
    char limit[32];
    std::snprintf(limit, sizeof limit, "%g", timeout_s);
    return Status::Error("'" + argv[0] + "' killed after its time limit of " + limit + " s");
  }
  result.exit_code = ExitCode(wait_status);
  result.wall_s = std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  result.peak_rss_mib = usage.ru_maxrss / 1024.0;  // Linux reports KiB
  return result;
}

}  // namespace galimo::report
