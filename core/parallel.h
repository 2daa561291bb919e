// A minimal fork-join loop over [0, n) on a few threads (the service machine has 2 cores).
// Each worker gets one contiguous chunk, so results merged in chunk order are deterministic.
#pragma once

#include <algorithm>
#include <cstddef>
#include <thread>
#include <vector>

namespace hexmesh::detail {

inline int WorkerCount(std::size_t n) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  return static_cast<int>(std::min<std::size_t>(std::min(hw, 4u), std::max<std::size_t>(1, n / 65536)));
}

// f(chunk, begin, end) for chunk in [0, chunks); returns the number of chunks used.
template <class F>
int ParallelChunks(std::size_t n, F&& f) {
  const int chunks = WorkerCount(n);
  if (chunks <= 1) {
    f(0, std::size_t{0}, n);
    return 1;
  }
  std::vector<std::thread> threads;
  for (int c = 1; c < chunks; ++c)
    threads.emplace_back([&, c] { f(c, n * c / chunks, n * (c + 1) / chunks); });
  f(0, std::size_t{0}, n / chunks);
  for (auto& t : threads) t.join();
  return chunks;
}

// f(task) for task in [0, tasks), spread over up to `workers` threads, each taking the tasks
// task = worker, worker + workers, ... in order.
template <class F>
void ParallelTasks(std::size_t tasks, int workers, F&& f) {
  const unsigned hw = std::max(1u, std::thread::hardware_concurrency());
  const std::size_t n = std::min<std::size_t>({tasks, static_cast<std::size_t>(std::max(workers, 1)), hw});
  auto run = [&](std::size_t w) {
    for (std::size_t t = w; t < tasks; t += n) f(t);
  };
  std::vector<std::thread> threads;
  for (std::size_t w = 1; w < n; ++w) threads.emplace_back(run, w);
  run(0);
  for (auto& t : threads) t.join();
}

}  // namespace hexmesh::detail
