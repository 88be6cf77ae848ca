#include "progress.hpp"

#include <unistd.h>

#include <cstdio>

namespace segcat::cli {

ProgressBar::ProgressBar(std::string label, std::optional<std::size_t> total, bool quiet)
    : label_(std::move(label)),
      total_(total),
      enabled_(!quiet && isatty(STDERR_FILENO) == 1),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

ProgressBar::~ProgressBar() {
  finish();
}

void ProgressBar::tick() {
  ++done_;
  if (!enabled_) return;
  const auto now = std::chrono::steady_clock::now();
  // Redraw at most 10 times a second: the bar must not cost what it measures.
  if (drawn_ && now - last_draw_ < std::chrono::milliseconds(100) && (!total_ || done_ < *total_)) {
    return;
  }
  last_draw_ = now;
  drawn_ = true;
  const double seconds = std::chrono::duration<double>(now - start_).count();
  const double fps = seconds > 0 ? done_ / seconds : 0.0;
  if (total_ && *total_ > 0) {
    constexpr int kWidth = 30;
    const double share = std::min(1.0, static_cast<double>(done_) / *total_);
    const int filled = static_cast<int>(share * kWidth);
    const double eta = fps > 0 ? (*total_ - std::min(done_, *total_)) / fps : 0.0;
    std::fprintf(stderr, "\r%s [%.*s%*s] %zu/%zu %.1f fps ETA %.0f s ", label_.c_str(), filled,
                 "##############################", kWidth - filled, "", done_, *total_, fps, eta);
  } else {
    std::fprintf(stderr, "\r%s %zu frames %.1f fps ", label_.c_str(), done_, fps);
  }
  std::fflush(stderr);
}

void ProgressBar::finish() {
  if (enabled_ && drawn_) {
    std::fprintf(stderr, "\r\033[K");
    std::fflush(stderr);
    drawn_ = false;
  }
}

}  // namespace segcat::cli
