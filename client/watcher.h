// A background thread that runs a check every `period` until the check returns true (its
// work is done) or the Watcher is destroyed, which wakes and joins it at once. Shared by the
// CLI's local --deadline (commands.cc) and the cancel-on-Ctrl-C of remote calls (remote.cc).
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <thread>
#include <utility>

namespace hexmesh::cli {

class Watcher {
 public:
  Watcher(std::chrono::milliseconds period, std::function<bool()> check) {
    thread_ = std::thread([this, period, check = std::move(check)] {
      std::unique_lock<std::mutex> lock(mutex_);
      while (!done_) {
        if (check()) return;
        wake_.wait_for(lock, period);
      }
    });
  }
  Watcher(const Watcher&) = delete;
  Watcher& operator=(const Watcher&) = delete;
  ~Watcher() {
    if (!thread_.joinable()) return;
    {
      std::lock_guard<std::mutex> lock(mutex_);
      done_ = true;
    }
    wake_.notify_all();
    thread_.join();
  }

 private:
  std::mutex mutex_;
  std::condition_variable wake_;
  bool done_ = false;
  std::thread thread_;
};

}  // namespace hexmesh::cli
