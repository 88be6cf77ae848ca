// A progress bar for long commands: frames, fps, ETA on a terminal; silent when stderr is piped.
#pragma once

#include <chrono>
#include <optional>
#include <string>

namespace segcat::cli {

class ProgressBar {
 public:
  // `total` frames when known; `quiet` silences it even on a terminal.
  ProgressBar(std::string label, std::optional<std::size_t> total, bool quiet);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;
  // One more frame done.
  void tick();
  // Clears the bar's line.
  void finish();
  std::size_t done() const { return done_; }

 private:
  std::string label_;
  std::optional<std::size_t> total_;
  bool enabled_;
  std::size_t done_ = 0;
  std::chrono::steady_clock::time_point start_;
  std::chrono::steady_clock::time_point last_draw_;
  bool drawn_ = false;
};

}  // namespace segcat::cli
