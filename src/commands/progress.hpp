// Progress of a run on stderr (a bar redrawn in place on a terminal, plain lines otherwise, as in
// a log file), and the steady clock that the run's wall-time figures are taken with.
#pragma once
#include <chrono>
#include <string>

namespace granmps {

using Clock = std::chrono::steady_clock;

inline double seconds_since(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

class Progress {
 public:
  // interval: wall s between the plain lines written when stderr is not a terminal. muted: no
  // line at all, warnings neither (a distributed run's processes but the writing one).
  Progress(bool quiet, double interval, bool muted = false);
  // A line, unless quiet.
  void say(const std::string& line);
  // Printed even with --quiet: something the user must know about (a retried step).
  void warn(const std::string& line);
  // The bar, or a plain line: simulated time, dt, speed, PPE iterations and the time left.
  void update(double t, double end, double dt, double steps_per_s, int ppe, double eta);
  // Ends a bar drawn in place with a line break.
  void finish();

 private:
  static std::string eta_text(double seconds);
  bool quiet_, muted_, tty_ = false, bar_shown_ = false;
  double interval_;
  Clock::time_point last_ = Clock::now();
};

}  // namespace granmps
