#pragma once
// A log line budget per kind of event, so a peer flooding bad messages cannot flood the log:
// at most `burst` lines per kind every `window`; the next allowed line reports how many were
// suppressed. The caller does the logging (spdlog stays in .cpp files).

#include <chrono>
#include <cstdint>
#include <map>
#include <string>

namespace galimo {

class RateLimitedLog {
 public:
  using Clock = std::chrono::steady_clock;
  explicit RateLimitedLog(int burst = 5, Clock::duration window = std::chrono::seconds(10))
      : burst_(burst), window_(window) {}

  // True if a line of this kind may be written now; *suppressed = lines dropped since the last.
  bool Allow(const std::string& kind, Clock::time_point now, std::int64_t* suppressed) {
    Budget& b = budgets_[kind];
    if (now - b.window_start >= window_) {
      b.window_start = now;
      b.used = 0;
    }
    if (b.used >= burst_) {
      ++b.suppressed;
      return false;
    }
    ++b.used;
    *suppressed = b.suppressed;
    b.suppressed = 0;
    return true;
  }

 private:
  struct Budget {
    Clock::time_point window_start{};
    int used = 0;
    std::int64_t suppressed = 0;
  };
  int burst_;
  Clock::duration window_;
  std::map<std::string, Budget> budgets_;
};

}  // namespace galimo
