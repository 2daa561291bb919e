// A fixed pool of meshing threads with a short queue: the server never meshes on gRPC's
// threads, and a job past `workers + max_queued` accepted jobs is refused at once (the
// caller answers RESOURCE_EXHAUSTED), so memory never grows without bound.
#pragma once

#include <condition_variable>
#include <cstddef>
#include <deque>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

namespace hexmesh::server {

class WorkerPool {
 public:
  // `workers` >= 1 threads; at most `max_queued` jobs wait for one.
  WorkerPool(int workers, int max_queued);
  ~WorkerPool();  // Shutdown()
  WorkerPool(const WorkerPool&) = delete;
  WorkerPool& operator=(const WorkerPool&) = delete;

  // Runs `job` on a worker, now or after the jobs queued before it. false (and `job` is not
  // kept) when every worker is busy and the queue is full, or after Shutdown().
  bool TrySubmit(std::function<void()> job);

  // Lets the queued and running jobs finish, then joins the threads. Idempotent.
  void Shutdown();

  int workers() const { return static_cast<int>(threads_.size()); }
  int max_queued() const { return max_queued_; }
  int busy() const;    // jobs running
  int queued() const;  // jobs waiting

 private:
  void Loop();

  const int max_queued_;
  mutable std::mutex mutex_;
  std::condition_variable wake_;
  std::deque<std::function<void()>> queue_;
  int busy_ = 0;
  bool stopping_ = false;
  std::vector<std::thread> threads_;
};

}  // namespace hexmesh::server
