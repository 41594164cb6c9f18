// SIGINT and SIGTERM during a run only raise a flag: the run finishes its step, writes a
// checkpoint and its outputs, and exits with exit_interrupted. A second signal falls back to the
// default action.
#pragma once
#include <csignal>

namespace granmps {

// Catches the two signals while it lives (catch_signals; else it leaves the handlers alone),
// and clears the flag when it starts.
class StopSignalGuard {
 public:
  explicit StopSignalGuard(bool catch_signals);
  ~StopSignalGuard();
  StopSignalGuard(const StopSignalGuard&) = delete;
  StopSignalGuard& operator=(const StopSignalGuard&) = delete;

 private:
  bool active_;
  struct sigaction old_int_ {};
  struct sigaction old_term_ {};
};

// The signal caught since the guard started, or 0.
int stop_signal_received();

}  // namespace granmps
