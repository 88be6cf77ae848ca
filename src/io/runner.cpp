// The pipelined stream runner: a pool of worker threads sharing the read, process, encode and
// finish stages of a stream through a fixed set of slots; with `realtime`, a capture thread that
// paces the recording and drops what the pipeline cannot take.
#include "segcat/runner.hpp"

#include "reservoir.hpp"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <deque>
#include <exception>
#include <mutex>
#include <thread>

namespace segcat {
namespace {

class SteadyClock final : public RunnerClock {
 public:
  double now() override {
    return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch())
        .count();
  }
  void sleepUntil(double t, const std::function<bool()>& cancelled) override {
    for (;;) {
      if (cancelled && cancelled()) return;
      const double left = t - now();
      if (left <= 0.0) return;
      std::this_thread::sleep_for(std::chrono::duration<double>(std::min(left, 0.02)));
    }
  }
};

enum class SlotState {
  free,
  reading,
  read,
  preparing,
  prepared,
  processing,
  processed,
  encoding,
  encoded,
  finishing
};
enum class Task { none, read, prepare, process, encode, finish };

// The shared state of one run(); every member below `mutex` is guarded by it.
class Run {
 public:
  Run(const RunnerStages& stages, const RunnerParams& params, RunnerClock& clock, int slots)
      : stages_(stages), params_(params), clock_(clock), slots_(slots) {
    state_.assign(static_cast<std::size_t>(slots), SlotState::free);
    seq_.assign(static_cast<std::size_t>(slots), -1);
    times_.assign(static_cast<std::size_t>(slots), FrameTimes{});
    for (int s = 0; s < slots; ++s) free_.push_back(s);
  }

  RunnerStats run() {
    std::thread capture;
    std::vector<std::thread> workers;
    try {
      if (params_.realtime) capture = std::thread([this] { captureLoop(); });
      for (int w = 1; w < params_.threads; ++w) workers.emplace_back([this, w] { workerLoop(w); });
    } catch (...) {  // std::system_error: no more threads
      fail(std::current_exception());
    }
    workerLoop(0);
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    cv_.notify_all();
    for (std::thread& t : workers) t.join();
    if (capture.joinable()) capture.join();
    if (error_) std::rethrow_exception(error_);
    return stats_;
  }

 private:
  bool cancelled() const { return stop_.load(); }

  void fail(std::exception_ptr e) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!error_) error_ = std::move(e);
      stop_ = true;
    }
    cv_.notify_all();
  }

  // Every frame through and every slot back (the capture thread, if any, has ended).
  bool done() const {
    return eof_ && static_cast<int>(free_.size()) == slots_ && (!params_.realtime || captured_);
  }

  // The next task for worker `w`, its slot set and its state moved on; Task::none when there is
  // nothing to do now.
  Task pick(int w, int& slot) {
    if (w == 0) {
      for (int s = 0; s < slots_; ++s) {
        if (state_[s] == SlotState::encoded && seq_[s] == next_finish_) {
          state_[s] = SlotState::finishing;
          slot = s;
          return Task::finish;
        }
      }
    }
    // With a prepare stage, frames go read → prepare → process; the prepare of frame n waits for
    // the process of frame n − 2 (the pipeline holds at most two frames between the stages).
    std::deque<int>& to_process = stages_.prepare ? prepared_q_ : read_q_;
    if (!processing_ && !to_process.empty()) {
      slot = to_process.front();
      to_process.pop_front();
      state_[slot] = SlotState::processing;
      if (!stages_.prepare) seq_[slot] = next_seq_++;
      processing_ = true;
      return Task::process;
    }
    if (stages_.prepare && !preparing_ && !read_q_.empty() && next_seq_ - processed_ <= 1) {
      slot = read_q_.front();
      read_q_.pop_front();
      state_[slot] = SlotState::preparing;
      seq_[slot] = next_seq_++;
      preparing_ = true;
      return Task::prepare;
    }
    if (!params_.realtime && !reading_ && !eof_ && !free_.empty()) {
      slot = free_.front();
      free_.pop_front();
      state_[slot] = SlotState::reading;
      reading_ = true;
      return Task::read;
    }
    if (!processed_q_.empty()) {
      slot = processed_q_.front();
      processed_q_.pop_front();
      state_[slot] = SlotState::encoding;
      return Task::encode;
    }
    return Task::none;
  }

  void workerLoop(int w) {
    std::unique_lock<std::mutex> lock(mutex_);
    for (;;) {
      if (stop_ || done()) return;
      int slot = -1;
      const Task task = pick(w, slot);
      if (task == Task::none) {
        cv_.wait(lock);
        continue;
      }
      lock.unlock();
      bool more = true;
      try {
        switch (task) {
          case Task::read:
            more = stages_.read(slot);
            break;
          case Task::prepare:
            stages_.prepare(slot);
            break;
          case Task::process:
            stages_.process(slot);
            break;
          case Task::encode:
            stages_.encode(slot);
            break;
          case Task::finish:
            more = stages_.finish(slot, times_[slot]);
            break;
          case Task::none:
            break;
        }
      } catch (...) {
        fail(std::current_exception());
        return;
      }
      const double now = clock_.now();
      lock.lock();
      switch (task) {
        case Task::read:
          reading_ = false;
          if (more) {
            ++stats_.read;
            times_[slot].captured = now;
            state_[slot] = SlotState::read;
            read_q_.push_back(slot);
          } else {
            eof_ = true;
            state_[slot] = SlotState::free;
            free_.push_front(slot);
          }
          break;
        case Task::prepare:
          preparing_ = false;
          state_[slot] = SlotState::prepared;
          prepared_q_.push_back(slot);
          break;
        case Task::process:
          processing_ = false;
          ++processed_;
          times_[slot].processed = now;
          state_[slot] = SlotState::processed;
          processed_q_.push_back(slot);
          break;
        case Task::encode:
          times_[slot].encoded = now;
          state_[slot] = SlotState::encoded;
          break;
        case Task::finish:
          ++stats_.finished;
          ++next_finish_;
          state_[slot] = SlotState::free;
          free_.push_back(slot);
          if (!more) {
            stats_.stopped = true;
            stop_ = true;
          }
          break;
        case Task::none:
          break;
      }
      cv_.notify_all();
    }
  }

  // --realtime: the camera. Reads each frame, holds it until its capture time and hands it to the
  // pipeline through a mailbox of one frame: a frame still waiting there when the next arrives is
  // dropped, as is a frame the reader itself got too late (the next one would be there already).
  void captureLoop() {
    RealtimePacer pacer(params_.default_interval);
    bool warmed_up = false;
    const std::function<bool()> cancelled = [this] { return this->cancelled(); };
    try {
      while (!cancelled()) {
        int slot = -1;
        {
          std::unique_lock<std::mutex> lock(mutex_);
          cv_.wait(lock, [&] { return stop_ || !free_.empty() || !read_q_.empty(); });
          if (stop_) break;
          if (!free_.empty()) {
            slot = free_.front();
            free_.pop_front();
          } else {  // every other slot is behind the pipeline: the waiting frame is dropped
            slot = read_q_.front();
            read_q_.pop_front();
            ++stats_.dropped;
          }
          state_[slot] = SlotState::reading;
        }
        if (!stages_.read(slot)) {
          release(slot);
          break;
        }
        const double now = clock_.now();
        // Without a timestamp callback the source is a live camera: a frame is captured when read()
        // returns it (the camera's clock drifts from ours and its driver already paces the
        // stream), never held back and never found late.
        const bool live = !stages_.timestamp;
        const double capture = live ? now : pacer.capture(stages_.timestamp(slot), now);
        if (!live && pacer.superseded(capture, now)) {
          const int skip = pacer.framesToSkip(capture, now);
          int skipped = 0;
          bool more = true;
          for (; skipped < skip && more && !cancelled(); ++skipped) {
            more = stages_.skip ? stages_.skip() : stages_.read(slot);
          }
          if (!more) --skipped;  // the last attempt found the end
          pacer.skipped(skipped);
          {
            const std::lock_guard<std::mutex> lock(mutex_);
            ++stats_.read;
            stats_.dropped += 1 + skipped;
          }
          release(slot);
          if (!more) break;
          continue;
        }
        if (capture > now) clock_.sleepUntil(capture, cancelled);
        {
          const std::lock_guard<std::mutex> lock(mutex_);
          ++stats_.read;
          times_[slot] = FrameTimes{capture, 0.0, 0.0};
          while (!read_q_.empty()) {  // superseded before the pipeline took it
            const int old = read_q_.front();
            read_q_.pop_front();
            state_[old] = SlotState::free;
            free_.push_back(old);
            ++stats_.dropped;
          }
          state_[slot] = SlotState::read;
          read_q_.push_back(slot);
        }
        cv_.notify_all();
        if (params_.warm_up && !warmed_up) {  // the first frame, before the stream starts
          warmed_up = true;
          {
            std::unique_lock<std::mutex> lock(mutex_);
            cv_.wait(lock, [&] { return stop_ || processed_ > 0; });
          }
          pacer = RealtimePacer(params_.default_interval);  // the next frame starts the clock
        }
      }
    } catch (...) {
      fail(std::current_exception());
    }
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      eof_ = true;
      captured_ = true;
      for (int s = 0; s < slots_; ++s) {  // a slot the capture held when it stopped
        if (state_[s] == SlotState::reading) {
          state_[s] = SlotState::free;
          free_.push_back(s);
        }
      }
    }
    cv_.notify_all();
  }

  void release(int slot) {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      state_[slot] = SlotState::free;
      free_.push_front(slot);
    }
    cv_.notify_all();
  }

  const RunnerStages& stages_;
  const RunnerParams& params_;
  RunnerClock& clock_;
  const int slots_;
  std::atomic<bool> stop_{false};

  std::mutex mutex_;
  std::condition_variable cv_;
  std::vector<SlotState> state_;
  std::vector<std::int64_t> seq_;  // stream order, given when the pipeline takes the frame
  std::vector<FrameTimes> times_;
  std::deque<int> free_, read_q_, prepared_q_, processed_q_;
  bool reading_ = false, preparing_ = false, processing_ = false;
  std::int64_t processed_ = 0;  // frames through the pipeline stage
  bool eof_ = false;
  bool captured_ = false;  // the capture thread has ended
  std::int64_t next_seq_ = 0, next_finish_ = 0;
  std::exception_ptr error_;
  RunnerStats stats_;
};

}  // namespace

RunnerClock& steadyRunnerClock() {
  static SteadyClock clock;
  return clock;
}

FrameRunner::FrameRunner(RunnerParams params, RunnerClock* clock)
    : params_(params), clock_(clock != nullptr ? clock : &steadyRunnerClock()) {
  params_.threads = std::clamp(params_.threads, 1, 64);
  if (!(params_.default_interval > 0.0) || !std::isfinite(params_.default_interval)) {
    params_.default_interval = 1.0 / 30.0;
  }
  const int automatic = params_.threads + (params_.realtime ? 3 : 1);
  slots_ = params_.frames_in_flight > 0 ? params_.frames_in_flight : automatic;
  slots_ = std::max(slots_, params_.realtime ? 3 : 1);
}

RunnerStats FrameRunner::run(const RunnerStages& stages) {
  if (params_.threads == 1 && !params_.realtime) {
    // One thread: each frame through every stage before the next is read (slot 0 only).
    RunnerStats stats;
    FrameTimes times;
    while (stages.read(0)) {
      ++stats.read;
      times.captured = clock_->now();
      if (stages.prepare) stages.prepare(0);
      stages.process(0);
      times.processed = clock_->now();
      stages.encode(0);
      times.encoded = clock_->now();
      const bool more = stages.finish(0, times);
      ++stats.finished;
      if (!more) {
        stats.stopped = true;
        break;
      }
    }
    return stats;
  }
  Run run(stages, params_, *clock_, slots_);
  return run.run();
}

// ---- RealtimePacer ------------------------------------------------------------------------------

RealtimePacer::RealtimePacer(double default_interval)
    : default_interval_(default_interval), interval_(default_interval) {}

double RealtimePacer::capture(double timestamp, double now) {
  if (!started_) {
    started_ = true;
    last_timestamp_ = timestamp;
    last_capture_ = now;
    skipped_ = 0;
    return now;
  }
  const double dt = timestamp - last_timestamp_;
  if (std::isfinite(dt) && dt > 0.0) {
    if (skipped_ == 0) interval_ = dt;
    last_capture_ += dt;
  } else {
    last_capture_ += default_interval_ * (1 + skipped_);
  }
  if (std::isfinite(timestamp)) last_timestamp_ = timestamp;
  skipped_ = 0;
  return last_capture_;
}

bool RealtimePacer::superseded(double capture, double now) const {
  return now > capture + interval_;
}

int RealtimePacer::framesToSkip(double capture, double now) const {
  const double behind = (now - capture) / interval_;
  if (!(behind > 1.0)) return 0;
  return static_cast<int>(std::min(std::floor(behind) - 1.0, 100000.0));
}

// ---- LatencyStats -------------------------------------------------------------------------------

void LatencyStats::add(double ms) {
  max_ = count_ == 0 ? ms : std::max(max_, ms);
  ++count_;
  io::reservoirAdd(samples_, random_, count_, kMaxSamples, ms);
}

double LatencyStats::quantile(double q) const {
  return io::sampleQuantile(samples_, q);
}

nlohmann::json LatencyStats::json() const {
  if (count_ == 0) return {{"frames", 0}};
  return {{"p50", quantile(0.5)},
          {"p90", quantile(0.9)},
          {"p99", quantile(0.99)},
          {"max", max_},
          {"frames", count_}};
}

}  // namespace segcat
