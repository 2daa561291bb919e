// InOrderAttempts: the results and messages of attempts run ahead are those of running them
// in turn; attempts not taken are stopped; the caller's cancel flag stops the wait.
#include "core/in_order_attempts.h"

#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

#include <gtest/gtest.h>

namespace hexmesh {
namespace {

// A made-up attempt: logs its start and end, works a few milliseconds polling its cancel flag
// (attempts listed in `endless` work until it is raised), and gives 10 * index.
struct FakeAttempts {
  std::mutex mutex;
  std::vector<long> started, stopped;
  std::set<long> endless;
  std::set<std::thread::id> threads;

  Result<long> operator()(long index, const RunContext& ctx) {
    {
      std::lock_guard<std::mutex> lock(mutex);
      started.push_back(index);
      threads.insert(std::this_thread::get_id());
    }
    ctx.note(LogLevel::kInfo, "start " + std::to_string(index));
    ctx.report("fit", 0.5, "half of " + std::to_string(index));
    const bool forever = endless.count(index) > 0;
    for (int step = 0; forever || step < 20; ++step) {
      if (ctx.cancelled()) {
        std::lock_guard<std::mutex> lock(mutex);
        stopped.push_back(index);
        return Cancelled("stopped");
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(1));
    }
    ctx.note(LogLevel::kInfo, "end " + std::to_string(index));
    return 10 * index;
  }
};

// The caller's context, recording what reaches it.
struct Recorder {
  std::vector<std::string> lines;
  RunContext ctx;
  Recorder() {
    ctx.log = [this](LogLevel, std::string_view m) { lines.emplace_back(m); };
    ctx.progress = [this](std::string_view stage, double, std::string_view m) {
      lines.push_back(std::string(stage) + ": " + std::string(m));
    };
  }
};

TEST(InOrderAttempts, AttemptsRunAheadGiveTheResultsAndMessagesOfRunningThemInTurn) {
  // Each row: the attempts run ahead before each take, and the attempt taken. The caller
  // guesses wrong twice (1 and 4 are run ahead and never taken).
  struct Step {
    std::vector<long> ahead;
    long take;
  };
  const std::vector<Step> steps = {{{-1, 0}, -1}, {{0, 1}, 0}, {{2, 3}, 2}, {{3, 4}, 3}, {{}, 5}};
  for (int threads : {1, 2, 3}) {
    FakeAttempts fake;
    Recorder caller;
    std::vector<long> taken;
    {
      InOrderAttempts<long> runner(threads, std::ref(fake), caller.ctx);
      for (const Step& s : steps) {
        for (long a : s.ahead) runner.RunAhead(a, s.take);
        auto r = runner.Take(s.take);
        ASSERT_TRUE(r.ok()) << r.error().message;
        taken.push_back(*r);
      }
      runner.StopAll();
    }
    EXPECT_EQ(taken, (std::vector<long>{-10, 0, 20, 30, 50})) << threads << " threads";
    std::vector<std::string> in_turn;
    for (long i : {-1L, 0L, 2L, 3L, 5L})
      for (const char* what : {"start ", "fit: half of ", "end "}) in_turn.push_back(what + std::to_string(i));
    EXPECT_EQ(caller.lines, in_turn) << threads << " threads";
    if (threads == 1) {
      EXPECT_EQ(fake.started, (std::vector<long>{-1, 0, 2, 3, 5}));  // nothing ahead
      EXPECT_EQ(fake.threads.size(), 1u);
      EXPECT_EQ(*fake.threads.begin(), std::this_thread::get_id());
    } else {
      EXPECT_GT(fake.threads.size(), 1u);
      EXPECT_EQ(std::set<long>(fake.started.begin(), fake.started.end()).count(1), 1u) << "1 was run ahead";
    }
  }
}

TEST(InOrderAttempts, AnAttemptNotTakenIsStopped) {
  FakeAttempts fake;
  fake.endless = {1, 7};
  Recorder caller;
  {
    InOrderAttempts<long> runner(3, std::ref(fake), caller.ctx);
    runner.RunAhead(0, 2);
    runner.RunAhead(1, 2);
    auto r = runner.Take(2);  // 0 and 1 are passed over: stopped (1 would never end)
    ASSERT_TRUE(r.ok());
    EXPECT_EQ(*r, 20);
    runner.RunAhead(7, 8);
  }  // the destructor stops 7
  std::lock_guard<std::mutex> lock(fake.mutex);
  const std::set<long> stopped(fake.stopped.begin(), fake.stopped.end());
  EXPECT_EQ(stopped.count(1), 1u);
  EXPECT_EQ(stopped.count(7), 1u);
  EXPECT_EQ(caller.lines, (std::vector<std::string>{"start 2", "fit: half of 2", "end 2"}));
}

TEST(InOrderAttempts, TheCallersCancelFlagEndsTheWait) {
  FakeAttempts fake;
  fake.endless = {3};
  Recorder caller;
  std::atomic<bool> cancel{false};
  caller.ctx.cancel = &cancel;
  InOrderAttempts<long> runner(2, std::ref(fake), caller.ctx);
  runner.RunAhead(3, 3);
  std::thread raise([&cancel] {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    cancel = true;
  });
  auto r = runner.Take(3);
  raise.join();
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.error().code, ErrorCode::kCancelled);
  std::lock_guard<std::mutex> lock(fake.mutex);
  EXPECT_EQ(fake.stopped, (std::vector<long>{3}));
}

TEST(InOrderAttempts, ThreadsCountTheAttemptTheCallerRunsItself) {
  FakeAttempts fake;
  Recorder caller;
  InOrderAttempts<long> runner(2, std::ref(fake), caller.ctx);
  runner.RunAhead(5, 4);  // the caller will run 4 itself: one thread left, for 5
  runner.RunAhead(6, 4);  // none left
  auto r = runner.Take(4);
  ASSERT_TRUE(r.ok());
  runner.StopAll();
  std::lock_guard<std::mutex> lock(fake.mutex);
  EXPECT_EQ(std::set<long>(fake.started.begin(), fake.started.end()), (std::set<long>{4, 5}));
}

TEST(InOrderAttempts, WhatAnAttemptRunAheadThrowsReachesTheCaller) {
  Recorder caller;
  InOrderAttempts<long> runner(
      2, [](long, const RunContext&) -> Result<long> { throw std::runtime_error("out of luck"); }, caller.ctx);
  runner.RunAhead(1, 0);
  EXPECT_THROW(runner.Take(0), std::runtime_error);  // run here: thrown here
  EXPECT_THROW(runner.Take(1), std::runtime_error);  // run ahead: thrown here too
}

}  // namespace
}  // namespace hexmesh
