#pragma once
// Dispatch latencies in logarithmic bins (1 % wide, 1 us to 1000 s): constant memory, and a
// percentile costs one pass over the bins however many samples came in, so a flood of status
// requests cannot slow the event loop down (they used to copy and sort every sample).

#include <array>
#include <cmath>
#include <cstdint>

namespace galimo {

class LatencyHistogram {
 public:
  void Add(double ms) {
    ++counts_[Bin(ms)];
    ++total_;
  }
  std::int64_t count() const { return total_; }

  // The q-quantile [ms] (the upper edge of its bin, so within 1 %); 0 without samples.
  double Percentile(double q) const {
    if (total_ == 0) return 0.0;
    const auto rank = static_cast<std::int64_t>(std::ceil(q * static_cast<double>(total_)));
    std::int64_t seen = 0;
    for (int i = 0; i < kBins; ++i) {
      seen += counts_[i];
      if (seen >= rank) return kMinMs * std::pow(kGrowth, i + 1);
    }
    return kMinMs * std::pow(kGrowth, kBins);
  }

 private:
  static constexpr double kMinMs = 1e-3;
  static constexpr double kGrowth = 1.01;
  static constexpr int kBins = 1852;  // 1.01^1852 x 1 us ~ 1e6 ms

  static int Bin(double ms) {
    if (!(ms > kMinMs)) return 0;
    const int bin = static_cast<int>(std::log(ms / kMinMs) / std::log(kGrowth));
    return bin < kBins ? bin : kBins - 1;
  }

  std::array<std::int64_t, kBins> counts_{};
  std::int64_t total_ = 0;
};

}  // namespace galimo
