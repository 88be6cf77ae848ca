// The stream runner: results and order independent of the thread count, memory bounded by the
// slots, errors from every stage surfacing once, and the real-time capture schedule and drops
// (with an injected clock, so nothing depends on how fast the machine is).
#include "segcat/core.hpp"
#include "segcat/runner.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdint>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

namespace segcat {
namespace {

// A synthetic stream of `frames` frames whose per-frame "pipeline" is stateful (a running hash:
// any reordering changes every later value) and whose "writer" derives a value from it.
struct FakeStream {
  explicit FakeStream(int frames, int slots)
      : total(frames), slot_frame(slots), slot_state(slots) {}
  int total;
  int next = 0;
  std::uint64_t state = 1469598103934665603ull;
  std::vector<int> slot_frame;
  std::vector<std::uint64_t> slot_state;
  std::vector<std::uint64_t> encoded = std::vector<std::uint64_t>(static_cast<std::size_t>(total));
  std::vector<int> finished;  // source frames in the order finish() saw them
  std::vector<std::uint64_t> written;

  RunnerStages stages() {
    RunnerStages s;
    s.read = [this](int slot) {
      if (next >= total) return false;
      slot_frame[slot] = next++;
      return true;
    };
    s.skip = [this] { return next < total && ++next > 0; };
    s.timestamp = [this](int slot) { return slot_frame[slot] / 30.0; };
    s.process = [this](int slot) {
      state = (state ^ static_cast<std::uint64_t>(slot_frame[slot])) * 1099511628211ull;
      slot_state[slot] = state;
    };
    s.encode = [this](int slot) {
      encoded[static_cast<std::size_t>(slot_frame[slot])] = slot_state[slot] * 31 + 7;
    };
    s.finish = [this](int slot, const FrameTimes&) {
      finished.push_back(slot_frame[slot]);
      written.push_back(encoded[static_cast<std::size_t>(slot_frame[slot])]);
      return true;
    };
    return s;
  }
};

TEST(FrameRunner, ResultsAndOrderDoNotDependOnTheThreadCount) {
  std::vector<std::uint64_t> reference;
  for (const int threads : {1, 2, 3, 5}) {
    RunnerParams params;
    params.threads = threads;
    FrameRunner runner(params);
    FakeStream stream(60, runner.slots());
    const RunnerStats stats = runner.run(stream.stages());
    EXPECT_EQ(stats.read, 60);
    EXPECT_EQ(stats.finished, 60);
    EXPECT_EQ(stats.dropped, 0);
    EXPECT_FALSE(stats.stopped);
    ASSERT_EQ(stream.finished.size(), 60u);
    for (int i = 0; i < 60; ++i) EXPECT_EQ(stream.finished[static_cast<std::size_t>(i)], i);
    if (reference.empty()) {
      reference = stream.written;
    } else {
      EXPECT_EQ(stream.written, reference) << threads << " threads";
    }
  }
}

// With a prepare stage every frame is prepared, then processed, both in stream order; the prepare
// of frame n waits for the process of frame n - 2 (checked in every call), and the results do not
// depend on the thread count.
TEST(FrameRunner, APrepareStageRunsInOrderAtMostOneFrameAheadOfProcess) {
  std::vector<std::uint64_t> reference;
  for (const int threads : {1, 2, 3}) {
    RunnerParams params;
    params.threads = threads;
    FrameRunner runner(params);
    FakeStream stream(60, runner.slots());
    RunnerStages stages = stream.stages();
    std::atomic<int> prepared{0}, processed{0}, violations{0};
    std::vector<std::uint64_t> prepared_value(static_cast<std::size_t>(runner.slots()));
    stages.prepare = [&](int slot) {
      const int n = stream.slot_frame[static_cast<std::size_t>(slot)];
      if (n != prepared.load() || processed.load() < n - 1) ++violations;
      prepared_value[static_cast<std::size_t>(slot)] = static_cast<std::uint64_t>(n) * 977 + 1;
      ++prepared;
    };
    const auto process = stages.process;
    stages.process = [&, process](int slot) {
      const int n = stream.slot_frame[static_cast<std::size_t>(slot)];
      if (n != processed.load() || prepared.load() <= n ||
          prepared_value[static_cast<std::size_t>(slot)] !=
              static_cast<std::uint64_t>(n) * 977 + 1) {
        ++violations;
      }
      std::this_thread::sleep_for(std::chrono::microseconds(200));  // a slow process stage
      process(slot);
      ++processed;
    };
    const RunnerStats stats = runner.run(stages);
    EXPECT_EQ(stats.finished, 60) << threads;
    EXPECT_EQ(prepared.load(), 60) << threads;
    EXPECT_EQ(violations.load(), 0) << threads << " threads";
    if (reference.empty()) {
      reference = stream.written;
    } else {
      EXPECT_EQ(stream.written, reference) << threads << " threads";
    }
  }
}

TEST(FrameRunner, DefaultSlotsAreThreadsPlusOne) {
  RunnerParams params;
  params.threads = 3;
  EXPECT_EQ(FrameRunner(params).slots(), 4);
  params.frames_in_flight = 7;
  EXPECT_EQ(FrameRunner(params).slots(), 7);
  params = RunnerParams{};
  params.threads = 1;
  params.realtime = true;
  EXPECT_EQ(FrameRunner(params).slots(), 4);  // reading, waiting, processing, writing
  params.frames_in_flight = 2;
  EXPECT_EQ(FrameRunner(params).slots(), 3);  // never fewer than reading, waiting, processing
}

// A writer stuck on frame 0: the reader fills every slot and then waits; it never reads a frame
// for which no slot is free (checked at every read).
TEST(FrameRunner, ASlowWriterStopsTheReaderAtThePoolSize) {
  for (const int threads : {2, 3}) {
    RunnerParams params;
    params.threads = threads;
    FrameRunner runner(params);
    const int slots = runner.slots();
    FakeStream stream(40, slots);
    RunnerStages stages = stream.stages();
    std::mutex mutex;
    std::condition_variable cv;
    int reads = 0, finishes = 0, most_in_flight = 0;
    bool violated = false;
    const auto read = stages.read;
    stages.read = [&](int slot) {
      {
        const std::lock_guard<std::mutex> lock(mutex);
        const int in_flight = reads - finishes + 1;
        if (in_flight > slots) violated = true;
        most_in_flight = std::max(most_in_flight, in_flight);
      }
      const bool more = read(slot);
      {
        const std::lock_guard<std::mutex> lock(mutex);
        if (more) ++reads;
      }
      cv.notify_all();
      return more;
    };
    const auto encode = stages.encode;
    bool filled = false;
    stages.encode = [&](int slot) {
      if (stream.slot_frame[slot] == 0) {  // wait until every slot holds a frame
        std::unique_lock<std::mutex> lock(mutex);
        filled = cv.wait_for(lock, std::chrono::seconds(30), [&] { return reads == slots; });
      }
      encode(slot);
    };
    const auto finish = stages.finish;
    stages.finish = [&](int slot, const FrameTimes& t) {
      {
        const std::lock_guard<std::mutex> lock(mutex);
        ++finishes;
      }
      return finish(slot, t);
    };
    const RunnerStats stats = runner.run(stages);
    EXPECT_TRUE(filled) << threads << " threads";
    EXPECT_FALSE(violated) << threads << " threads";
    EXPECT_EQ(most_in_flight, slots);
    EXPECT_EQ(stats.finished, 40);
  }
}

enum class Failing { read, process, encode, finish };

// A clock that never moves: real time never finds a frame late, and never waits.
class FrozenClock final : public RunnerClock {
 public:
  double now() override { return 0.0; }
  void sleepUntil(double, const std::function<bool()>&) override {}
};

// An Error thrown on any thread at frame 7 of 30 ends run() with that Error on the calling
// thread, every thread stopped, no later frame finished.
TEST(FrameRunner, AnErrorInAnyStageSurfacesOnceOnTheCallingThread) {
  for (const bool realtime : {false, true}) {
    for (const int threads : {1, 2, 3}) {
      for (const Failing failing :
           {Failing::read, Failing::process, Failing::encode, Failing::finish}) {
        RunnerParams params;
        params.threads = threads;
        params.realtime = realtime;
        FrozenClock clock;
        FrameRunner runner(params, &clock);
        FakeStream stream(30, runner.slots());
        RunnerStages stages = stream.stages();
        // Real time may drop frame 7 itself: every frame from 7 on fails.
        const auto fail_at = [&](Failing stage, int frame) {
          if (stage == failing && frame >= 7) throw Error("frame-000007.depth.png", "truncated");
        };
        const auto read = stages.read;
        stages.read = [&, read](int slot) {
          fail_at(Failing::read, stream.next);
          return read(slot);
        };
        const auto process = stages.process;
        stages.process = [&, process](int slot) {
          fail_at(Failing::process, stream.slot_frame[slot]);
          process(slot);
        };
        const auto encode = stages.encode;
        stages.encode = [&, encode](int slot) {
          fail_at(Failing::encode, stream.slot_frame[slot]);
          encode(slot);
        };
        const auto finish = stages.finish;
        stages.finish = [&, finish](int slot, const FrameTimes& t) {
          fail_at(Failing::finish, stream.slot_frame[slot]);
          return finish(slot, t);
        };
        const std::string what = "threads " + std::to_string(threads) + " stage " +
                                 std::to_string(static_cast<int>(failing)) +
                                 (realtime ? " realtime" : "");
        try {
          runner.run(stages);
          ADD_FAILURE() << what << ": no error";
        } catch (const Error& e) {
          EXPECT_EQ(std::string(e.what()), "frame-000007.depth.png: truncated") << what;
        }
        for (const int f : stream.finished) EXPECT_LT(f, 7) << what;
      }
    }
  }
}

TEST(FrameRunner, FinishReturningFalseStopsTheRunWithoutError) {
  for (const int threads : {1, 3}) {
    RunnerParams params;
    params.threads = threads;
    FrameRunner runner(params);
    FakeStream stream(50, runner.slots());
    RunnerStages stages = stream.stages();
    const auto finish = stages.finish;
    stages.finish = [&](int slot, const FrameTimes& t) {
      finish(slot, t);
      return stream.slot_frame[slot] < 4;
    };
    const RunnerStats stats = runner.run(stages);
    EXPECT_TRUE(stats.stopped);
    EXPECT_EQ(stats.finished, 5);
    EXPECT_EQ(stream.finished, (std::vector<int>{0, 1, 2, 3, 4}));
  }
}

// ---- real time ---------------------------------------------------------------------------------

TEST(RealtimePacer, CapturesFramesAtTheirTimestampsFromTheFirstFrame) {
  RealtimePacer pacer(1.0 / 30.0);
  EXPECT_DOUBLE_EQ(pacer.capture(100.0, 5.0), 5.0);  // the first frame: now
  EXPECT_DOUBLE_EQ(pacer.capture(100.05, 5.001), 5.05);
  EXPECT_DOUBLE_EQ(pacer.interval(), 100.05 - 100.0);
  EXPECT_FALSE(pacer.superseded(5.05, 5.06));
  EXPECT_FALSE(pacer.superseded(5.05, 5.05 + pacer.interval()));
  EXPECT_TRUE(pacer.superseded(5.05, 5.11));
  EXPECT_EQ(pacer.framesToSkip(5.05, 5.05 + 0.5 * pacer.interval()), 0);
  EXPECT_EQ(pacer.framesToSkip(5.05, 5.05 + 1.5 * pacer.interval()), 0);
  EXPECT_EQ(pacer.framesToSkip(5.05, 5.05 + 4.5 * pacer.interval()), 3);
}

TEST(RealtimePacer, NonIncreasingTimestampsGetTheDefaultInterval) {
  RealtimePacer pacer(0.1);
  EXPECT_DOUBLE_EQ(pacer.capture(0.0, 1.0), 1.0);
  EXPECT_DOUBLE_EQ(pacer.capture(0.0, 1.0), 1.1);
  EXPECT_DOUBLE_EQ(pacer.capture(-1.0, 1.0), 1.2);
  EXPECT_NEAR(pacer.capture(std::nan(""), 1.0), 1.3, 1e-12);
  pacer.skipped(2);  // two frames stepped over unread: three intervals to the next
  EXPECT_NEAR(pacer.capture(-1.0, 1.0), 1.6, 1e-12);
  EXPECT_DOUBLE_EQ(pacer.interval(), 0.1);
}

TEST(RealtimePacer, SkippedFramesKeepTheTimestampScheduleButNotTheInterval) {
  RealtimePacer pacer(1.0 / 30.0);
  pacer.capture(0.0, 0.0);
  pacer.capture(0.04, 0.0);  // interval 0.04
  pacer.skipped(3);
  EXPECT_DOUBLE_EQ(pacer.capture(0.2, 0.0), 0.2);  // timestamps say where it belongs
  EXPECT_DOUBLE_EQ(pacer.interval(), 0.04);        // 0.16 spans four frames: not an interval
}

// A clock that moves only when the test says; the capture thread's sleeps wait for it.
class TestClock final : public RunnerClock {
 public:
  double now() override {
    const std::lock_guard<std::mutex> lock(mutex_);
    return now_;
  }
  void sleepUntil(double t, const std::function<bool()>& cancelled) override {
    std::unique_lock<std::mutex> lock(mutex_);
    sleeping_ = t;
    cv_.notify_all();
    while (now_ < t && !(cancelled && cancelled())) {
      cv_.wait_for(lock, std::chrono::milliseconds(5));
    }
    sleeping_.reset();
  }
  void advanceTo(double t) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      now_ = t;
    }
    cv_.notify_all();
  }
  // True once the capture thread sleeps until `t` (false after 30 s: the test failed).
  bool waitForSleeper(double t) {
    std::unique_lock<std::mutex> lock(mutex_);
    return cv_.wait_for(lock, std::chrono::seconds(30),
                        [&] { return sleeping_ && std::abs(*sleeping_ - t) < 1e-12; });
  }

 private:
  std::mutex mutex_;
  std::condition_variable cv_;
  double now_ = 0.0;
  std::optional<double> sleeping_;
};

// Five frames at 30 Hz; the pipeline is held on frame 0 while frames 1 and 2 arrive (1 is
// superseded by 2 in the mailbox), and frame 4 is read long after frame 5 would have arrived:
// frames 0, 2, 3 are processed, 1 and 4 dropped, every step forced by the test.
TEST(FrameRunner, RealtimeDropsTheFramesThePipelineIsTooBusyToTake) {
  TestClock clock;
  RunnerParams params;
  params.threads = 1;
  params.realtime = true;
  params.warm_up = false;  // the clock runs from frame 0, which the test holds
  FrameRunner runner(params, &clock);
  FakeStream stream(5, runner.slots());
  RunnerStages stages = stream.stages();
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<int> entered;
  int released = -1;  // process() of frames up to this one may return
  const auto process = stages.process;
  stages.process = [&](int slot) {
    const int frame = stream.slot_frame[slot];
    std::unique_lock<std::mutex> lock(mutex);
    entered.push_back(frame);
    cv.notify_all();
    cv.wait_for(lock, std::chrono::seconds(30), [&] { return released >= frame; });
    lock.unlock();
    process(slot);
  };
  std::vector<FrameTimes> times;
  const auto finish = stages.finish;
  stages.finish = [&](int slot, const FrameTimes& t) {
    times.push_back(t);
    return finish(slot, t);
  };
  const auto wait_entered = [&](int frame) {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::seconds(30), [&] {
      return std::find(entered.begin(), entered.end(), frame) != entered.end();
    });
  };
  const auto release = [&](int frame) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      released = frame;
    }
    cv.notify_all();
  };
  RunnerStats stats;
  std::thread run([&] { stats = runner.run(stages); });
  const double dt = 1.0 / 30.0;
  EXPECT_TRUE(wait_entered(0));  // frame 0 captured at 0 and taken by the pipeline
  EXPECT_TRUE(clock.waitForSleeper(dt));
  clock.advanceTo(dt);  // frame 1 arrives and waits
  EXPECT_TRUE(clock.waitForSleeper(2 * dt));
  clock.advanceTo(2 * dt);  // frame 2 arrives: frame 1 is dropped
  EXPECT_TRUE(clock.waitForSleeper(3 * dt));
  release(0);
  EXPECT_TRUE(wait_entered(2));
  clock.advanceTo(3 * dt + 10 * dt);  // frame 3 handed over late; frame 4 is read superseded
  release(100);
  run.join();
  EXPECT_EQ(stream.finished, (std::vector<int>{0, 2, 3}));
  EXPECT_EQ(stats.read, 5);
  EXPECT_EQ(stats.finished, 3);
  EXPECT_EQ(stats.dropped, 2);
  ASSERT_EQ(times.size(), 3u);
  EXPECT_DOUBLE_EQ(times[0].captured, 0.0);
  EXPECT_DOUBLE_EQ(times[1].captured, 2 * dt);  // the schedule, not when the pipeline took it
  EXPECT_DOUBLE_EQ(times[1].processed, 13 * dt);
  EXPECT_DOUBLE_EQ(times[2].captured, 3 * dt);
}

// With warm_up (the default) the stream starts once frame 0 is through the pipeline: while frame 0
// is held nothing else is captured, however far the clock moves; then frame 1 is captured at once
// and the later frames by their timestamps from there; none is dropped.
TEST(FrameRunner, RealtimeStartsTheStreamAfterTheFirstFrame) {
  TestClock clock;
  RunnerParams params;
  params.threads = 1;
  params.realtime = true;
  FrameRunner runner(params, &clock);
  FakeStream stream(3, runner.slots());
  RunnerStages stages = stream.stages();
  std::mutex mutex;
  std::condition_variable cv;
  std::vector<int> entered;  // frames the pipeline took, in order
  int reads = 0;
  bool released = false;
  const auto read = stages.read;
  stages.read = [&](int slot) {
    {
      const std::lock_guard<std::mutex> lock(mutex);
      ++reads;
    }
    return read(slot);
  };
  const auto process = stages.process;
  stages.process = [&](int slot) {
    {
      std::unique_lock<std::mutex> lock(mutex);
      entered.push_back(stream.slot_frame[slot]);
      cv.notify_all();
      if (stream.slot_frame[slot] == 0) {
        cv.wait_for(lock, std::chrono::seconds(30), [&] { return released; });
      }
    }
    process(slot);
  };
  std::vector<double> captured;
  const auto finish = stages.finish;
  stages.finish = [&](int slot, const FrameTimes& t) {
    captured.push_back(t.captured);
    return finish(slot, t);
  };
  const auto wait_entered = [&](std::size_t frames) {
    std::unique_lock<std::mutex> lock(mutex);
    return cv.wait_for(lock, std::chrono::seconds(30), [&] { return entered.size() >= frames; });
  };
  RunnerStats stats;
  std::thread run([&] { stats = runner.run(stages); });
  EXPECT_TRUE(wait_entered(1));
  const double dt = 1.0 / 30.0;
  clock.advanceTo(10 * dt);  // frame 0 takes ten frame intervals
  std::this_thread::sleep_for(std::chrono::milliseconds(50));
  {
    const std::lock_guard<std::mutex> lock(mutex);
    EXPECT_EQ(reads, 1);  // nothing read while frame 0 is in the pipeline
    released = true;
  }
  cv.notify_all();
  EXPECT_TRUE(wait_entered(2));                // frame 1, captured at once, taken
  EXPECT_TRUE(clock.waitForSleeper(11 * dt));  // frame 2: one interval after frame 1
  clock.advanceTo(11 * dt);
  run.join();
  EXPECT_EQ(entered, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(stream.finished, (std::vector<int>{0, 1, 2}));
  EXPECT_EQ(stats.dropped, 0);
  ASSERT_EQ(captured.size(), 3u);
  EXPECT_DOUBLE_EQ(captured[0], 0.0);
  EXPECT_DOUBLE_EQ(captured[1], 10 * dt);
  EXPECT_DOUBLE_EQ(captured[2], 11 * dt);
}

// A pipeline slower than the stream (30 ms of sleep per frame, frames 1 ms apart): whatever the
// machine's speed, frames are dropped, and every frame is either finished (in order) or dropped.
TEST(FrameRunner, RealtimeWithASlowStageDropsAndAccountsForEveryFrame) {
  for (const int threads : {1, 2}) {
    RunnerParams params;
    params.threads = threads;
    params.realtime = true;
    FrameRunner runner(params);
    FakeStream stream(20, runner.slots());
    RunnerStages stages = stream.stages();
    stages.timestamp = [&](int slot) { return stream.slot_frame[slot] * 0.001; };
    const auto process = stages.process;
    stages.process = [&](int slot) {
      std::this_thread::sleep_for(std::chrono::milliseconds(30));
      process(slot);
    };
    const RunnerStats stats = runner.run(stages);
    EXPECT_EQ(stats.finished + stats.dropped, 20) << threads;
    EXPECT_GE(stats.dropped, 10) << threads;
    EXPECT_GE(stats.finished, 1) << threads;
    ASSERT_FALSE(stream.finished.empty());  // (even frame 0 may be superseded before it is taken)
    for (std::size_t i = 1; i < stream.finished.size(); ++i) {
      EXPECT_GT(stream.finished[i], stream.finished[i - 1]);
    }
  }
}

// A live camera (no timestamp callback): frames are captured when read, never held back or found
// late whatever their timestamps; every frame is finished or dropped.
TEST(FrameRunner, RealtimeFromALiveCameraCapturesFramesWhenRead) {
  TestClock clock;
  clock.advanceTo(5.0);
  RunnerParams params;
  params.threads = 2;
  params.realtime = true;
  FrameRunner runner(params, &clock);
  FakeStream stream(30, runner.slots());
  RunnerStages stages = stream.stages();
  stages.timestamp = nullptr;
  std::vector<double> captured;
  const auto finish = stages.finish;
  stages.finish = [&](int slot, const FrameTimes& t) {
    captured.push_back(t.captured);
    return finish(slot, t);
  };
  const RunnerStats stats = runner.run(stages);  // never sleeps: the test clock never moves
  EXPECT_EQ(stats.read, 30);
  EXPECT_EQ(stats.finished + stats.dropped, 30);
  ASSERT_FALSE(captured.empty());
  for (const double c : captured) EXPECT_DOUBLE_EQ(c, 5.0);
}

TEST(LatencyStats, PercentilesOfTheSamples) {
  LatencyStats stats;
  EXPECT_TRUE(std::isnan(stats.quantile(0.5)));
  EXPECT_EQ(stats.json()["frames"], 0);
  for (int i = 100; i >= 1; --i) stats.add(i);
  EXPECT_EQ(stats.count(), 100u);
  EXPECT_DOUBLE_EQ(stats.quantile(0.5), 51.0);
  EXPECT_DOUBLE_EQ(stats.quantile(0.9), 90.0);
  EXPECT_DOUBLE_EQ(stats.quantile(0.99), 99.0);
  EXPECT_DOUBLE_EQ(stats.max(), 100.0);
  const nlohmann::json j = stats.json();
  EXPECT_EQ(j["frames"], 100);
  EXPECT_DOUBLE_EQ(j["p99"].get<double>(), 99.0);
  for (int i = 0; i < 20000; ++i) stats.add(1.0);  // beyond the reservoir: count and max exact
  EXPECT_EQ(stats.count(), 20100u);
  EXPECT_DOUBLE_EQ(stats.max(), 100.0);
  EXPECT_DOUBLE_EQ(stats.quantile(0.5), 1.0);
}

}  // namespace
}  // namespace segcat
