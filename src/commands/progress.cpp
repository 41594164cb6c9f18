#include "commands/progress.hpp"

#include <fmt/format.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>

namespace granmps {

Progress::Progress(bool quiet, double interval, bool muted)
    : quiet_(quiet || muted), muted_(muted), interval_(interval) {
  tty_ = ::isatty(STDERR_FILENO) == 1;
}

void Progress::say(const std::string& line) {
  if (!quiet_) warn(line);
}

void Progress::warn(const std::string& line) {
  if (muted_) return;
  if (bar_shown_) fmt::print(stderr, "\n");
  bar_shown_ = false;
  fmt::print(stderr, "{}\n", line);
}

void Progress::update(double t, double end, double dt, double steps_per_s, int ppe, double eta) {
  if (quiet_ || seconds_since(last_) < (tty_ ? 0.25 : interval_)) return;
  last_ = Clock::now();
  const double frac = end > 0.0 ? std::min(1.0, t / end) : 1.0;
  const std::string figures =
      fmt::format("t = {:.4f} s / {:.4f} s  dt = {:.2e} s  {:.0f} steps/s  PPE {} it  ETA {}", t,
                  end, dt, steps_per_s, ppe, eta_text(eta));
  if (tty_) {
    constexpr int width = 30;
    const int filled = static_cast<int>(frac * width);
    fmt::print(stderr, "\r[{}{}] {:3.0f}%  {}\x1b[K", std::string(filled, '#'),
               std::string(width - filled, '.'), 100.0 * frac, figures);
    bar_shown_ = true;
  } else {
    fmt::print(stderr, "{:3.0f}%  {}\n", 100.0 * frac, figures);
  }
}

void Progress::finish() {
  if (bar_shown_ && !quiet_) fmt::print(stderr, "\n");
  bar_shown_ = false;
}

std::string Progress::eta_text(double seconds) {
  const long s = std::lround(seconds);
  if (s >= 3600) return fmt::format("{} h {:02} min", s / 3600, (s % 3600) / 60);
  if (s >= 60) return fmt::format("{} min {:02} s", s / 60, s % 60);
  return fmt::format("{} s", s);
}

}  // namespace granmps
