#pragma once
// Fixed-partition parallel loop (pure): item i always runs the same code whatever the thread
// count, so results do not depend on it. Items are dealt round-robin in blocks for load balance.

#include <algorithm>
#include <thread>
#include <vector>

namespace galimo::synth {

template <class Fn>
void ParallelFor(int num_items, int threads, int block, Fn&& fn) {
  threads = std::max(1, std::min(threads, (num_items + block - 1) / block));
  auto worker = [&](int k) {
    for (int start = k * block; start < num_items; start += threads * block) {
      for (int i = start; i < std::min(num_items, start + block); ++i) fn(i);
    }
  };
  if (threads == 1) {
    worker(0);
    return;
  }
  std::vector<std::thread> pool;
  for (int k = 1; k < threads; ++k) pool.emplace_back(worker, k);
  worker(0);
  for (std::thread& t : pool) t.join();
}

}  // namespace galimo::synth
