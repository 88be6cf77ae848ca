// The pipelined stream runner (docs/architecture.md "The stream runner"): reading + decoding, the
// per-frame pipeline, and encoding + writing of a stream's outputs on separate threads, through a
// fixed pool of frame buffers ("slots") that cycle read → processed → encoded → finished → free.
// With `realtime` a capture thread paces the recording by its timestamps, as a camera would
// deliver it, and frames the pipeline is too busy to take are dropped and counted.
#pragma once

#include <nlohmann/json.hpp>

#include <cstddef>
#include <cstdint>
#include <functional>
#include <vector>

namespace segcat {

// Run options of the stream commands (`--threads`, `--realtime`): flags only, not config keys.
struct RunnerParams {
  int threads = 2;  // threads sharing the stages; 1 = every stage on the calling thread
  // Slots (frame buffers) cycling through the stages; 0 = threads + 1 (real time: threads + 3,
  // for the frame being read, the one waiting for the pipeline and the one it processes).
  int frames_in_flight = 0;
  bool realtime = false;  // pace by timestamps on a capture thread; drop frames when behind
  double default_interval = 1.0 / 30.0;  // s: capture interval where timestamps do not increase
  // Real time: the stream starts once the pipeline has processed its first frame, as a node is
  // up before its camera streams to it. The first frame costs ~5x a later one (fresh buffers
  // fault in, the odometry's first pyramid), which would otherwise drop the next frame of every
  // run; it is still timed and its latency counted. false: the clock runs from the first frame.
  bool warm_up = true;
};

// Seconds on a monotonic clock; injectable so the real-time logic can be tested without timing.
class RunnerClock {
 public:
  virtual ~RunnerClock() = default;
  virtual double now() = 0;
  // Returns at `t` (or at once when it has passed); may return early when `cancelled()` is true.
  virtual void sleepUntil(double t, const std::function<bool()>& cancelled) = 0;
};

// std::chrono::steady_clock; sleeps in steps of at most 20 ms so a failing run stops promptly.
RunnerClock& steadyRunnerClock();

// When one frame passed each stage, on the runner's clock (s). `captured`: with `realtime` the
// time a camera would have delivered it (the pacing schedule, even when the reader was late),
// else the time its reading finished; `processed`: the pipeline stage returned; `encoded`: the
// encode stage (image files written) returned.
struct FrameTimes {
  double captured = 0.0;
  double processed = 0.0;
  double encoded = 0.0;
};

// The callbacks of one run. Every callback gets a slot index in [0, FrameRunner::slots()); the
// caller owns one buffer set per slot. Exceptions thrown by any callback stop the run: the first
// one is rethrown by run() on the calling thread after every thread has stopped.
struct RunnerStages {
  // Reads the next frame into `slot`; false at the end of the stream. One at a time, in order.
  std::function<bool(int slot)> read;
  // Real-time only: steps over the next frame without decoding it; false at the end. Optional
  // (without it a skipped frame is read and discarded).
  std::function<bool()> skip;
  // Real-time only: the timestamp (s) of the frame read into `slot`.
  std::function<double(int slot)> timestamp;
  // Optional: the part of the per-frame pipeline that needs nothing of the frame before it
  // (Pipeline::prepare). One at a time, in stream order; the prepare of frame n + 1 runs beside
  // the process of frame n, and waits for the process of frame n − 1 to end.
  std::function<void(int slot)> prepare;
  // The per-frame pipeline. One at a time, in stream order (after the frame's prepare, if any).
  std::function<void(int slot)> process;
  // Encoding and writing a processed frame's files. Any thread; several slots at once.
  std::function<void(int slot)> encode;
  // In stream order, always on the calling thread (frames.jsonl, video, statistics, a window);
  // false stops the run early (no error).
  std::function<bool(int slot, const FrameTimes& times)> finish;
};

struct RunnerStats {
  std::int64_t read = 0;      // frames read and decoded
  std::int64_t finished = 0;  // frames through every stage
  std::int64_t dropped = 0;   // real-time: frames not processed (superseded, or skipped unread)
  bool stopped = false;       // finish() returned false
};

// Runs the stages of a stream with `params.threads` threads. Stages are taken by priority
// (finish, process, read, encode), so the serial stages keep flowing and memory stays bounded by
// the slots: a slow writer stops the reader once every slot is in use.
class FrameRunner {
 public:
  explicit FrameRunner(RunnerParams params = {}, RunnerClock* clock = nullptr);
  int slots() const { return slots_; }
  const RunnerParams& params() const { return params_; }
  RunnerStats run(const RunnerStages& stages);

 private:
  RunnerParams params_;
  RunnerClock* clock_;
  int slots_;
};

// The capture schedule of --realtime (a camera emulated from a recording's timestamps), kept
// apart from the threads so it can be tested exactly.
class RealtimePacer {
 public:
  explicit RealtimePacer(double default_interval = 1.0 / 30.0);
  // The capture time (clock s) of the next decoded frame, of `timestamp` (s), read at `now`: the
  // first frame is captured at `now`; each later one its timestamp's advance over the previous
  // decoded frame later (default_interval per frame when timestamps do not increase, including
  // the frames skipped since).
  double capture(double timestamp, double now);
  // True when a frame captured at `capture` is already superseded at `now`: the next frame would
  // have arrived (one interval later).
  bool superseded(double capture, double now) const;
  // Frames to step over unread after a superseded one so the next read is due again.
  int framesToSkip(double capture, double now) const;
  // Counts frames stepped over without decoding (they advance the schedule by an interval each
  // when timestamps give none).
  void skipped(int frames) { skipped_ += frames; }
  double interval() const { return interval_; }

 private:
  double default_interval_;
  double interval_;  // the last positive timestamp interval, else default_interval
  bool started_ = false;
  double last_timestamp_ = 0.0;
  double last_capture_ = 0.0;
  int skipped_ = 0;
};

// Percentiles of per-frame latencies (ms) with bounded memory: exact up to kMaxSamples frames,
// from a uniform reservoir sample beyond; count and max always exact.
class LatencyStats {
 public:
  static constexpr std::size_t kMaxSamples = 8192;
  void add(double ms);
  std::size_t count() const { return count_; }
  double quantile(double q) const;  // NaN without samples
  double max() const { return max_; }
  nlohmann::json json() const;  // {"p50", "p90", "p99", "max", "frames"}

 private:
  std::vector<double> samples_;
  std::size_t count_ = 0;
  double max_ = 0.0;
  std::uint64_t random_ = 0x9E3779B97F4A7C15ull;
};

}  // namespace segcat
