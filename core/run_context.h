// The run context passed to every stage: cancellation, progress and logging, with no
// global state. All members are optional; a default RunContext runs silently to the end.
#pragma once

#include <atomic>
#include <functional>
#include <string_view>

namespace hexmesh {

enum class LogLevel { kDebug, kInfo, kWarning };

struct RunContext {
  // Polled between and inside stages; when it reads true the stage returns kCancelled.
  const std::atomic<bool>* cancel = nullptr;
  // stage: a stable stage name ("recognize", "refine", ...); fraction in [0, 1] within it.
  std::function<void(std::string_view stage, double fraction, std::string_view message)> progress;
  std::function<void(LogLevel level, std::string_view message)> log;

  bool cancelled() const { return cancel != nullptr && cancel->load(std::memory_order_relaxed); }
  void report(std::string_view stage, double fraction, std::string_view message = {}) const {
    if (progress) progress(stage, fraction, message);
  }
  void note(LogLevel level, std::string_view message) const {
    if (log) log(level, message);
  }
};

}  // namespace hexmesh
