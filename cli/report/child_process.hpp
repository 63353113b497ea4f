#pragma once
// Runs a program as a child process with a given stdin and collects its stdout and stderr, its wall
// time and peak memory (glue: the report's chart renderer and the benchmarks use it). Safe in a
// multi-threaded process: the pipes are close-on-exec, the child is started with posix_spawnp and
// reaped by its own pid.

#include <string>
#include <string_view>
#include <vector>

#include "common/status.hpp"

namespace galimo::report {

struct ChildResult {
  int exit_code = 0;    // the child's exit status; 128 + n when killed by signal n
  std::string out;      // everything it wrote to stdout (bytes)
  std::string err;      // everything it wrote to stderr
  double wall_s = 0.0;        // start -> exit [s]
  double peak_rss_mib = 0.0;  // the child's peak resident set (wait4's ru_maxrss) [MiB]
};

// argv[0] is looked up on PATH unless it holds a '/'. `input` is written to the child's stdin,
// which is then closed. Errors: the program cannot be started (the message holds strerror and
// argv[0]), a pipe fails, or the child runs past `timeout_s` (it is killed with SIGKILL).
// Precondition: !argv.empty(), timeout_s > 0.
StatusOr<ChildResult> RunChild(const std::vector<std::string>& argv, std::string_view input,
                               double timeout_s);

}  // namespace galimo::report
