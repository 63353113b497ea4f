#include "tests/slurm/slurm_lab.hpp"

#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <sched.h>
#include <signal.h>
#include <sys/prctl.h>
#include <sys/socket.h>
#include <sys/un.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstddef>
#include <cstdlib>
#include <cstring>
#include <fstream>
#include <sstream>
#include <thread>
#include <utility>

#include "tests/common/test_process.hpp"

namespace galimo::testing {
namespace fs = std::filesystem;

namespace {

using Clock = std::chrono::steady_clock;

constexpr const char* kMarker = "GALIMO_SLURM_LAB";
constexpr const char* kDirPrefix = "galimo-slurm-";
constexpr const char* kLockName = "galimo-slurm-lab";  // labs take turns on a machine
constexpr int kLockWaitS = 600;

const std::vector<std::string> kPrograms = {"munged", "mungekey", "slurmctld", "slurmd", "sbatch",
                                            "squeue", "scontrol", "scancel", "sinfo", "srun"};

// In a forked child before exec: `env` set, and PATH with the sbin directories (the daemons live
// there; a test's PATH may lack them).
void SetChildEnvironment(const EnvVars& env) {
  const char* path = std::getenv("PATH");
  const std::string full = std::string(path ? path : "/usr/bin:/bin") + ":/usr/sbin:/sbin";
  ::setenv("PATH", full.c_str(), 1);
  for (const auto& [name, value] : env) ::setenv(name.c_str(), value.c_str(), 1);
}

// In a forked child before exec: die with the test process, stdin empty, the environment above.
void PrepareChild(pid_t parent, const EnvVars& env) {
  DieWithParent(parent);
  SetChildEnvironment(env);
}

// A TCP port nobody listens on right now (the OS picks it; slurmctld and slurmd bind it soon after).
int FreePort() {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_addr.s_addr = htonl(INADDR_ANY);
  socklen_t size = sizeof address;
  int port = -1;
  if (::bind(fd, reinterpret_cast<sockaddr*>(&address), size) == 0 &&
      ::getsockname(fd, reinterpret_cast<sockaddr*>(&address), &size) == 0) {
    port = ntohs(address.sin_port);
  }
  ::close(fd);
  return port;
}

std::string ShortHostName() {
  char name[256] = {};
  ::gethostname(name, sizeof name - 1);
  const std::string host = name;
  return host.substr(0, host.find('.'));
}

int CpuCount() {
  cpu_set_t set;
  CPU_ZERO(&set);
  if (::sched_getaffinity(0, sizeof set, &set) != 0) return 1;
  return std::max(1, CPU_COUNT(&set));
}

// MemTotal of /proc/meminfo in MiB.
long MemoryMiB() {
  std::ifstream in("/proc/meminfo");
  std::string key;
  long kib = 0;
  while (in >> key >> kib) {
    if (key == "MemTotal:") return kib / 1024;
    in.ignore(1 << 10, '\n');
  }
  return 1024;
}

std::string MissingPrograms() {
  std::string missing;
  for (const std::string& p : kPrograms) {
    if (FindProgram(p).empty()) missing += (missing.empty() ? "" : " ") + p;
  }
  return missing;
}

std::string FileText(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Gone: reaped here (a daemon re-parented to us), no longer there, or a zombie someone else reaps.
bool Gone(pid_t pid) {
  int status = 0;
  if (::waitpid(pid, &status, WNOHANG) == pid) return true;
  if (::kill(pid, 0) != 0 && errno == ESRCH) return true;
  const std::string stat = FileText("/proc/" + std::to_string(pid) + "/stat");
  const std::size_t paren = stat.rfind(')');
  return paren != std::string::npos && paren + 2 < stat.size() && stat[paren + 2] == 'Z';
}

// SIGTERM, then SIGKILL after grace_ms; waits (bounded) until it is gone.
void Stop(pid_t pid, int grace_ms) {
  if (pid <= 1 || pid == ::getpid()) return;
  ::kill(pid, SIGTERM);
  if (WaitFor([&] { return Gone(pid); }, grace_ms, 20)) return;
  ::kill(pid, SIGKILL);
  WaitFor([&] { return Gone(pid); }, 5000, 20);
}

// The pid in `pid_file` if that process still runs with `dir` in its command line (a pid file of a
// killed run may name a pid the system gave to someone else since).
pid_t DaemonPid(const fs::path& pid_file, const fs::path& dir) {
  std::ifstream in(pid_file);
  long pid = 0;
  if (!(in >> pid) || pid <= 1) return -1;
  std::string cmdline = FileText("/proc/" + std::to_string(pid) + "/cmdline");
  std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
  return cmdline.find(dir.string() + "/") != std::string::npos ? static_cast<pid_t>(pid) : -1;
}

// Stops the daemons of the lab in `dir` by their pid files, kills whatever else of it runs, and
// removes the directory.
void Teardown(const fs::path& dir) {
  for (const char* file : {"slurmd.pid", "slurmctld.pid"}) {
    if (const pid_t pid = DaemonPid(dir / file, dir); pid > 0) Stop(pid, 10000);
  }
  for (pid_t pid : SlurmLab::Processes(dir)) {
    if (DaemonPid(dir / "munge" / "munged.pid", dir) == pid) continue;  // last: others need it
    ::kill(pid, SIGKILL);
    WaitFor([&] { return Gone(pid); }, 2000, 20);
  }
  if (const pid_t pid = DaemonPid(dir / "munge" / "munged.pid", dir); pid > 0) Stop(pid, 5000);
  std::error_code ec;
  fs::remove_all(dir, ec);
}

// Labs of test processes that no longer run.
void RemoveStaleLabs() {
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator(fs::temp_directory_path(), ec)) {
    const std::string name = entry.path().filename().string();
    if (name.rfind(kDirPrefix, 0) != 0) continue;
    const std::string digits = name.substr(std::string(kDirPrefix).size());
    if (digits.empty() || !std::all_of(digits.begin(), digits.end(), ::isdigit)) continue;
    const pid_t owner = static_cast<pid_t>(std::stol(digits));
    if (owner != ::getpid() && !(::kill(owner, 0) != 0 && errno == ESRCH)) continue;
    Teardown(entry.path());
  }
}

// The machine-wide lock of the labs: an abstract unix socket name (no file to leave behind; the
// kernel frees the name when the last process holding the socket ends). -1 after kLockWaitS.
int TakeLock() {
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  const std::string name = std::string(1, '\0') + kLockName;
  std::memcpy(address.sun_path, name.data(), name.size());
  const auto size = static_cast<socklen_t>(offsetof(sockaddr_un, sun_path) + name.size());
  const auto until = Clock::now() + std::chrono::seconds(kLockWaitS);
  while (Clock::now() < until) {
    const int fd = ::socket(AF_UNIX, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (fd < 0) return -1;
    if (::bind(fd, reinterpret_cast<sockaddr*>(&address), size) == 0) return fd;
    ::close(fd);
    if (errno != EADDRINUSE) return -1;
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
  }
  return -1;
}

// The guardian's life: wait until the test process is gone (the pipe's write end closes). One byte
// first means its destructor tore the lab down already; none means it died without: tear down here.
[[noreturn]] void RunGuardian(int read_fd, int lock_fd, const fs::path& dir) {
  // Only the pipe and the lock stay open: a copy of the write end would keep the pipe open, and
  // one of ctest's output pipes would make ctest wait for the guardian.
  const int high_read = ::fcntl(read_fd, F_DUPFD, 100), high_lock = ::fcntl(lock_fd, F_DUPFD, 100);
  ::dup2(high_read, 3);
  ::dup2(high_lock, 4);
  ::close_range(5, ~0U, 0);
  const int null_fd = ::open("/dev/null", O_RDWR);
  for (int fd = 0; fd <= 2; ++fd) ::dup2(null_fd, fd);
  if (null_fd > 4) ::close(null_fd);
  ::signal(SIGINT, SIG_IGN);
  ::signal(SIGHUP, SIG_IGN);
  char byte = 0;
  ssize_t n = -1;
  do {
    n = ::read(3, &byte, 1);
  } while (n < 0 && errno == EINTR);
  if (n != 1) Teardown(dir);
  std::_Exit(0);
}

// Starts the guardian: a child in a session of its own (a Ctrl-C of ctest reaches the test's
// process group, not it). Its pid and the pipe's write end, or -1 and -1.
std::pair<pid_t, int> StartGuardian(int lock_fd, const fs::path& dir) {
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0) return {-1, -1};
  const pid_t pid = ::fork();
  if (pid == 0) {
    ::setsid();
    RunGuardian(fds[0], lock_fd, dir);
  }
  ::close(fds[0]);
  if (pid < 0) {
    ::close(fds[1]);
    return {-1, -1};
  }
  return {pid, fds[1]};
}

}  // namespace

CommandResult RunCommand(const std::vector<std::string>& argv, const EnvVars& env, int timeout_ms) {
  return RunChild(argv, timeout_ms, [&env] { SetChildEnvironment(env); });
}

std::string SlurmLab::Unavailable() {
  if (::geteuid() != 0) {
    return "a Slurm lab runs munged, slurmctld and slurmd as root (this test runs as uid " +
           std::to_string(::geteuid()) + ")";
  }
  std::string missing = MissingPrograms();
  if (missing.empty()) return "";
  if (FindProgram("apt-get").empty()) {
    return "Slurm or munge missing (" + missing + ") and no apt-get to install them";
  }
  const std::vector<std::string> install = {"bash", GALIMO_SOURCE_DIR "/deploy/install-deps.sh"};
  const CommandResult r = RunCommand(install, {}, 600000);
  missing = MissingPrograms();
  if (missing.empty()) return "";
  return "Slurm or munge missing (" + missing + ") and not installable: " + Describe(install, r);
}

std::vector<pid_t> SlurmLab::Processes(const fs::path& dir) {
  const std::string marker = std::string(kMarker) + "=" + dir.string();
  std::vector<pid_t> pids;
  std::error_code ec;
  for (const auto& entry : fs::directory_iterator("/proc", ec)) {
    const std::string name = entry.path().filename().string();
    if (name.empty() || !std::all_of(name.begin(), name.end(), ::isdigit)) continue;
    const pid_t pid = static_cast<pid_t>(std::stol(name));
    if (pid == ::getpid() || Gone(pid)) continue;
    std::string environ = FileText(entry.path() / "environ");
    std::string cmdline = FileText(entry.path() / "cmdline");
    std::replace(environ.begin(), environ.end(), '\0', '\n');
    std::replace(cmdline.begin(), cmdline.end(), '\0', ' ');
    if (("\n" + environ + "\n").find("\n" + marker + "\n") != std::string::npos ||
        cmdline.find(dir.string() + "/") != std::string::npos) {
      pids.push_back(pid);
    }
  }
  return pids;
}

SlurmLab::SlurmLab(fs::path dir, int lock_fd, pid_t guardian_pid, int guardian_fd)
    : dir_(std::move(dir)), lock_fd_(lock_fd), guardian_pid_(guardian_pid), guardian_fd_(guardian_fd) {}

std::unique_ptr<SlurmLab> SlurmLab::Start(std::string* why) {
  const int lock = TakeLock();
  if (lock < 0) {
    *why = std::string("another Slurm lab held the lock @") + kLockName + " for " +
           std::to_string(kLockWaitS) + " s";
    return nullptr;
  }
  RemoveStaleLabs();
  const fs::path dir = fs::temp_directory_path() / (kDirPrefix + std::to_string(::getpid()));
  const auto [guardian_pid, guardian] = StartGuardian(lock, dir);
  if (guardian < 0) {
    ::close(lock);
    *why = std::string("cannot start the lab's guardian process: ") + std::strerror(errno);
    return nullptr;
  }
  // Daemons that fork away become our children, so that they are reaped when stopped.
  ::prctl(PR_SET_CHILD_SUBREAPER, 1);
  std::unique_ptr<SlurmLab> lab(new SlurmLab(dir, lock, guardian_pid, guardian));
  std::error_code ec;
  fs::remove_all(dir, ec);
  for (const char* sub : {"munge", "state", "spool", "logs"}) fs::create_directories(dir / sub, ec);
  // munged wants every directory above its socket searchable by all.
  fs::permissions(dir, fs::perms::owner_all | fs::perms::group_read | fs::perms::group_exec |
                           fs::perms::others_read | fs::perms::others_exec, ec);
  if (!lab->StartMunge(why) || !lab->WriteConfig(why) || !lab->StartSlurm(why)) return nullptr;
  return lab;
}

pid_t SlurmLab::Spawn(const std::vector<std::string>& argv, const fs::path& log) const {
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    PrepareChild(parent, Env());
    const int fd = ::open(log.c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ExecArgv(argv);
  }
  return pid;
}

bool SlurmLab::Daemon(const std::vector<std::string>& argv, const std::string& log,
                      std::string* why) {
  const pid_t parent = ::getpid();
  const pid_t pid = ::fork();
  if (pid == 0) {
    PrepareChild(parent, Env());
    const int fd = ::open((dir_ / "logs" / log).c_str(), O_WRONLY | O_CREAT | O_APPEND, 0644);
    if (fd >= 0) {
      ::dup2(fd, 1);
      ::dup2(fd, 2);
    }
    ExecArgv(argv);
  }
  const int code = pid > 0 ? WaitExit(pid, 20000) : -1;  // the daemon forks away and this returns
  if (code == 0) return true;
  if (pid > 0 && code < 0) ::kill(pid, SIGKILL);
  *why = argv.front() + " did not start (exit " + std::to_string(code) + "): " +
         FileText(dir_ / "logs" / log);
  return false;
}

bool SlurmLab::StartMunge(std::string* why) {
  const fs::path munge = dir_ / "munge";
  const std::vector<std::string> keygen = {"mungekey", "--create", "--keyfile=" + (munge / "munge.key").string()};
  const CommandResult made = RunCommand(keygen, Env(), 10000);
  if (made.exit_code != 0) {
    *why = Describe(keygen, made);
    return false;
  }
  return Daemon({"munged", "--key-file=" + (munge / "munge.key").string(),
                 "--socket=" + (munge / "munge.socket").string(),
                 "--pid-file=" + (munge / "munged.pid").string(),
                 "--log-file=" + (munge / "munged.log").string(),
                 "--seed-file=" + (munge / "munged.seed").string()},
                "munged.out", why);
}

bool SlurmLab::WriteConfig(std::string* why) {
  node_ = ShortHostName();
  cpus_ = CpuCount();
  const std::string d = dir_.string();
  std::ofstream conf(dir_ / "slurm.conf");
  conf << "# A throw-away one-node cluster of galimo's Slurm test (tests/slurm/slurm_lab.hpp).\n"
       << "ClusterName=galimolab\nSlurmctldHost=" << node_ << "\n"
       << "SlurmctldPort=" << FreePort() << "\nSlurmdPort=" << FreePort() << "\n"
       << "SlurmUser=root\nSlurmdUser=root\nAuthType=auth/munge\nCredType=cred/munge\n"
       // cred_expire is also how long a requeued job waits before it may start again (120 s
       // by default, slurm.conf(5)): 5 s keeps the requeue part of the test short.
       << "AuthInfo=socket=" << d << "/munge/munge.socket,cred_expire=5\n"
       << "StateSaveLocation=" << d << "/state\nSlurmdSpoolDir=" << d << "/spool\n"
       << "SlurmctldPidFile=" << d << "/slurmctld.pid\nSlurmdPidFile=" << d << "/slurmd.pid\n"
       << "SlurmctldLogFile=" << d << "/logs/slurmctld.log\nSlurmdLogFile=" << d << "/logs/slurmd.log\n"
       << "ProctrackType=proctrack/linuxproc\nTaskPlugin=task/none\n"
       << "SelectType=select/cons_tres\nSelectTypeParameters=CR_Core\nReturnToService=2\n"
       << "MpiDefault=none\nJobAcctGatherType=jobacct_gather/none\n"
       << "AccountingStorageType=accounting_storage/none\nJobCompType=jobcomp/none\n"
       << "MailProg=/bin/true\nSchedulerParameters=sched_interval=2\nKillWait=5\nInactiveLimit=0\n"
       << "NodeName=" << node_ << " CPUs=" << cpus_ << " RealMemory=" << MemoryMiB() * 3 / 4
       << " State=UNKNOWN\n"
       // A coordinator and two one-CPU workers need 3 CPUs: on a smaller machine two jobs may
       // share a core (the coordinator mostly waits on its sockets).
       << "PartitionName=" << partition_ << " Nodes=" << node_
       << " Default=YES MaxTime=INFINITE State=UP" << (cpus_ < 3 ? " OverSubscribe=FORCE:2" : "")
       << "\n";
  if (!conf) *why = "cannot write " + (dir_ / "slurm.conf").string();
  return static_cast<bool>(conf);
}

bool SlurmLab::StartSlurm(std::string* why) {
  const std::string conf = (dir_ / "slurm.conf").string();
  if (!Daemon({"slurmctld", "-f", conf}, "slurmctld.out", why)) return false;
  if (!WaitFor([&] { return Slurm({"scontrol", "ping"}, 5000).out.find("UP") != std::string::npos; },
               20000, 200)) {
    *why = "slurmctld does not answer `scontrol ping`: " + FileText(dir_ / "logs" / "slurmctld.log");
    return false;
  }
  if (!Daemon({"slurmd", "-f", conf}, "slurmd.out", why)) return false;
  std::string state;
  if (!WaitFor([&] {
        state = Slurm({"sinfo", "--noheader", "--Node", "--format", "%T"}, 5000).out;
        return state.rfind("idle", 0) == 0;
      }, 30000, 200)) {
    *why = "the node is not idle (sinfo: " + state + "): " + FileText(dir_ / "logs" / "slurmd.log");
    return false;
  }
  return true;
}

EnvVars SlurmLab::Env() const {
  return {{"SLURM_CONF", (dir_ / "slurm.conf").string()}, {kMarker, dir_.string()}};
}

CommandResult SlurmLab::Slurm(const std::vector<std::string>& argv, int timeout_ms) const {
  return RunCommand(argv, Env(), timeout_ms);
}

std::string SlurmLab::JobState(const std::string& job) const {
  std::string state = Slurm({"squeue", "--noheader", "--jobs", job, "--format", "%T"}, 10000).out;
  state = state.substr(0, state.find('\n'));
  return state;
}

// Workers first, so that none of them sees its coordinator go away; then everything else.
void SlurmLab::CancelJobs() {
  auto queued = [&](std::vector<std::string> filter) {
    std::vector<std::string> argv = {"squeue", "--noheader", "--format", "%i"};
    argv.insert(argv.end(), filter.begin(), filter.end());
    return Slurm(argv, 10000).out;
  };
  Slurm({"scancel", "--name", "galimo-worker"}, 10000);
  WaitFor([&] { return queued({"--name", "galimo-worker"}).empty(); }, 20000, 200);
  std::stringstream jobs(queued({}));
  for (std::string job; jobs >> job;) Slurm({"scancel", job}, 10000);
  WaitFor([&] { return queued({}).empty(); }, 20000, 200);
}

SlurmLab::~SlurmLab() {
  if (DaemonPid(dir_ / "slurmctld.pid", dir_) > 0) CancelJobs();
  Teardown(dir_);
  // The guardian's byte: nothing left to do. It exits, and with it the last hold on the lock.
  const char done = 'x';
  [[maybe_unused]] const ssize_t written = ::write(guardian_fd_, &done, 1);
  ::close(guardian_fd_);
  WaitExit(guardian_pid_, 10000);
  // Daemons re-parented to this process (a subreaper since Start) that died meanwhile.
  int status = 0;
  while (::waitpid(-1, &status, WNOHANG) > 0) {
  }
  ::prctl(PR_SET_CHILD_SUBREAPER, 0);
  ::close(lock_fd_);
}

}  // namespace galimo::testing
