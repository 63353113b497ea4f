#pragma once
// SlurmLab: a real one-node Slurm cluster for the tests, made from Debian's packages (munge,
// slurmctld, slurmd) and a throw-away configuration: every key, socket, state, spool, pid and log
// file in one directory, /tmp/galimo-slurm-<pid of the test>, the daemons as root on ports the OS
// had free, one node named `hostname -s` with the machine's CPU count (its affinity mask, as
// `nproc`) and a RealMemory below its memory, one default partition "lab". Clients reach it
// through SLURM_CONF (Env()).
//
// The destructor cancels every job (workers first), stops slurmd, slurmctld and munged by the pids
// in their pid files, kills what is left of the jobs, and removes the directory. Every process of
// the lab carries GALIMO_SLURM_LAB=<dir> in its environment (the daemons, and through sbatch's
// --export=ALL the jobs and their steps); that is how leftovers are found. When the test process
// dies without its destructor (SIGKILL, a ctest timeout, SIGTERM, a crash), a guardian process
// forked with the lab, in a session of its own, sees it go (a pipe closes) and tears the lab down
// the same way: no signal handler has to do it. At Start, directories of test processes that no
// longer run are also cleaned up (a guardian that was killed too). Labs of several test processes
// take turns, one at a time on the machine (an abstract unix socket name as the lock, held until
// the guardian is done).

#include <sys/types.h>

#include <filesystem>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "tests/common/run_command.hpp"

namespace galimo::testing {

using EnvVars = std::vector<std::pair<std::string, std::string>>;

// Runs argv (argv[0] looked up in PATH, plus /usr/sbin and /sbin) with `env` added to this
// process's environment and stdin from /dev/null; kills it after timeout_ms (exit_code -1).
CommandResult RunCommand(const std::vector<std::string>& argv, const EnvVars& env = {},
                         int timeout_ms = 30000);


class SlurmLab {
 public:
  // "" when a lab can run here: root, and the Slurm and munge programs present (installed with
  // deploy/install-deps.sh when missing and apt-get is there). Otherwise why not.
  static std::string Unavailable();

  // Starts munged, slurmctld and slurmd and waits for the node to be idle. Null with the reason
  // in *why (whatever was started is stopped again).
  static std::unique_ptr<SlurmLab> Start(std::string* why);

  ~SlurmLab();
  SlurmLab(const SlurmLab&) = delete;
  SlurmLab& operator=(const SlurmLab&) = delete;

  // SLURM_CONF and the lab's marker: add to every command that talks to the lab.
  EnvVars Env() const;
  // A Slurm client command (sbatch, squeue, scontrol, scancel) against the lab.
  CommandResult Slurm(const std::vector<std::string>& argv, int timeout_ms = 30000) const;
  // squeue's state of a job or array task ("RUNNING", "PENDING", ...; "" when gone).
  std::string JobState(const std::string& job) const;

  // Starts argv (argv[0] a path, or looked up in PATH) outside Slurm with the lab's environment,
  // stdout and stderr appended to `log`, SIGKILLed if the test process dies. Teardown kills it too;
  // the caller reaps it (WaitExit). -1 if fork failed.
  pid_t Spawn(const std::vector<std::string>& argv, const std::filesystem::path& log) const;

  // Scratch space of the test (shared storage of the cluster): removed with the lab.
  const std::filesystem::path& dir() const { return dir_; }
  const std::string& partition() const { return partition_; }
  int cpus() const { return cpus_; }

  // Processes (pids) that belong to the lab in `dir`: its marker in their environment or `dir` in
  // their command line. Empty once a lab is stopped.
  static std::vector<pid_t> Processes(const std::filesystem::path& dir);

 private:
  SlurmLab(std::filesystem::path dir, int lock_fd, pid_t guardian_pid, int guardian_fd);
  bool StartMunge(std::string* why);
  bool WriteConfig(std::string* why);
  bool StartSlurm(std::string* why);
  bool Daemon(const std::vector<std::string>& argv, const std::string& log, std::string* why);
  void CancelJobs();

  std::filesystem::path dir_;
  int lock_fd_ = -1;      // the machine-wide lock (the guardian holds a copy)
  pid_t guardian_pid_ = -1;
  int guardian_fd_ = -1;  // write end of the guardian's pipe
  std::string partition_ = "lab";
  std::string node_;
  int cpus_ = 1;
};

}  // namespace galimo::testing
